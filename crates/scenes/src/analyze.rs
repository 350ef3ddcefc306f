//! The numbers `soot analyze` reports of aggregates, as JSON: one object
//! of metrics per aggregate, and for several the statistics of each over
//! them. What `soot analyze --json` prints and Python's `analyze` returns.

use analysis::{summarize, Morphology, Summary};
use serde_json::{json, Map, Value};

/// The keys of an aggregate's metrics, in order.
pub const KEYS: [&str; 10] = [
    "n",
    "radius_of_gyration",
    "coordination_number",
    "convexity_3d",
    "convexity_2d",
    "convexity_2d_xy",
    "convexity_2d_xz",
    "convexity_2d_yz",
    "fractal_prefactor",
    "fractal_dimension",
];

/// The metrics of `m` in the order of [`KEYS`]; `None` where undefined.
pub fn values(m: &Morphology) -> [Option<f64>; 10] {
    [
        Some(m.n as f64),
        Some(m.radius_of_gyration),
        Some(m.coordination_number),
        Some(m.convexity_3d.value),
        Some(m.convexity_2d.mean),
        Some(m.convexity_2d.xy.value),
        Some(m.convexity_2d.xz.value),
        Some(m.convexity_2d.yz.value),
        m.fractal_prefactor,
        m.fractal_dimension.map(|d| d.value),
    ]
}

/// The metrics of `m` as JSON: `null` where undefined or not finite.
pub fn metrics_json(m: &Morphology) -> Value {
    let mut o = Map::new();
    for (k, v) in KEYS.iter().zip(values(m)) {
        let v = match (*k, v) {
            ("n", _) => json!(m.n),
            (_, Some(x)) if x.is_finite() => json!(x),
            _ => Value::Null,
        };
        o.insert((*k).to_string(), v);
    }
    Value::Object(o)
}

/// A summary as JSON (`null` for what is not finite).
pub fn summary_json(s: &Summary) -> Value {
    let f = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
    json!({"n": s.n, "mean": f(s.mean), "sd": f(s.sd), "ci95_low": f(s.ci95_low), "ci95_high": f(s.ci95_high)})
}

/// The statistics of each metric over `files` (those where it is defined).
pub fn ensemble(files: &[(String, Morphology)]) -> Vec<Summary> {
    (0..KEYS.len())
        .map(|k| {
            summarize(
                &files
                    .iter()
                    .filter_map(|(_, m)| values(m)[k])
                    .collect::<Vec<_>>(),
            )
        })
        .collect()
}

/// `soot analyze --json` of `files` (path, morphology): the metrics of one
/// file, or for several each file's with the statistics over them.
pub fn json(files: &[(String, Morphology)]) -> Value {
    if files.len() == 1 {
        return metrics_json(&files[0].1);
    }
    let list: Vec<Value> = files
        .iter()
        .map(|(p, m)| json!({"path": p, "metrics": metrics_json(m)}))
        .collect();
    let mut e = Map::new();
    for (k, s) in KEYS.iter().zip(ensemble(files)) {
        e.insert((*k).to_string(), summary_json(&s));
    }
    json!({"files": list, "ensemble": Value::Object(e)})
}
