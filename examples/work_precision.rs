//! Accuracy against cost for the two integrators (issue 2: "chart one
//! against the other"): `cargo run --release --example work_precision --
//! [OUT_DIR] [HORIZON_PS]` (defaults `runs/work_precision`, 50 ps).
//!
//! Three scenes of `benches/common`, all with the full restructuring model
//! set: the generated aggregate at 100 % necks (bonds and smooth central
//! forces only) and at 70 % necks (frictional contacts too), and the
//! compacted one without necks. Each is run from the same warmed-up state
//! over a fixed horizon with velocity Verlet, semi-implicit Euler and
//! multiple time stepping (`Respa`, van der Waals and capillary every
//! 10 steps) at time steps from 1/64 of Verlet's critical dt
//! (`Scene::critical_dt`) to 3 times it, plus the paper's 5 fs, where Respa
//! also runs with the slow models every 5, 20 and 40 steps. Accuracy:
//! the RMS position error at the horizon against a Verlet run at 1/256 of
//! the critical dt, and the largest energy-balance error over the run
//! (kinetic + stored + dissipated work, in kT at 300 K). Cost: wall seconds per simulated
//! nanosecond on one core. Writes `work_precision.csv` and
//! `work_precision.png`.

#[path = "../benches/common/mod.rs"]
mod common;
use scenes::output::font;

use common::Set;
use dem_core::{Integrator, Particles, Respa, Scene, SemiImplicitEuler, Vec3, VelocityVerlet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Boltzmann's constant times 300 K, J.
const KT: f64 = 1.380649e-23 * 300.0;
/// The paper's restructuring time step, s.
const DT_PAPER: f64 = 5e-15;
/// Time steps as fractions of velocity Verlet's critical dt.
/// Past 1 they probe how conservative the estimate is (semi-implicit Euler's
/// own estimate is about twice Verlet's with these dashpots).
const FRACTIONS: [f64; 11] = [
    1.0 / 64.0,
    1.0 / 32.0,
    1.0 / 16.0,
    0.125,
    0.25,
    0.5,
    0.9,
    1.1,
    1.5,
    2.0,
    3.0,
];
/// Steps between energy samples (a multiple of Respa's outer step, so that
/// its samples fall where its velocities are synchronised).
const ENERGY_EVERY: usize = 10;
/// Respa's outer step at every dt, in steps.
const RESPA_K: u32 = 10;
/// Respa's outer steps at the paper's dt.
const RESPA_K_PAPER: [u32; 3] = [5, 20, 40];

/// A scene to study: its name and how to build its warmed-up start.
struct Case {
    /// Identifier in the CSV.
    id: &'static str,
    /// Title in the chart and the log.
    name: &'static str,
    build: fn() -> (Particles, Scene),
}

fn necked() -> (Particles, Scene) {
    let (pos, rad) = common::aggregate();
    common::build(pos, rad, Set::Restructuring, 0.7)
}

fn bonded() -> (Particles, Scene) {
    let (pos, rad) = common::aggregate();
    common::build(pos, rad, Set::Restructuring, 1.0)
}

fn compacted() -> (Particles, Scene) {
    let (pos, rad) = common::compacted();
    common::build(pos, rad, Set::Restructuring, 0.0)
}

/// End state of one run.
struct Run {
    pos: Vec<Vec3>,
    /// Largest |E_total(t) - E_total(0)| over the run, sampled every
    /// [`ENERGY_EVERY`] steps, J.
    energy_error: f64,
    /// Wall time of the steps alone, s.
    wall: f64,
    steps: usize,
    dt: f64,
    /// False if a step failed or the state became non-finite.
    finite: bool,
}

/// `outer`: Respa's outer step in steps (van der Waals and capillary slow),
/// 1 for the single-rate integrators. The step count is a multiple of it
/// and of the energy samples' spacing.
fn run(
    case: &Case,
    integrator: &mut dyn Integrator,
    dt_wanted: f64,
    horizon: f64,
    outer: usize,
) -> Run {
    let (mut p, mut sc) = (case.build)();
    let every = lcm(ENERGY_EVERY, outer);
    if outer > 1 {
        sc.set_slow_models(&["vdw", "capillary"])
            .expect("the restructuring set has both");
    }
    let steps = outer * ((horizon / dt_wanted) / outer as f64).round().max(1.0) as usize;
    let dt = horizon / steps as f64;
    let e0 = sc.energy(&mut p).total();
    let mut wall = 0.0;
    let mut finite = true;
    let mut energy_error = 0.0f64;
    let mut done = 0;
    while done < steps && finite {
        let k = every.min(steps - done);
        let t = Instant::now();
        for _ in 0..k {
            if integrator.step(&mut p, &mut sc, dt).is_err() {
                finite = false;
                break;
            }
        }
        wall += t.elapsed().as_secs_f64();
        done += k;
        let e = sc.energy(&mut p).total();
        finite &= e.is_finite() && p.pos.iter().all(|x| x.iter().all(|c| c.is_finite()));
        energy_error = energy_error.max((e - e0).abs());
    }
    if !finite {
        energy_error = f64::INFINITY;
    }
    Run {
        pos: p.pos,
        energy_error,
        wall,
        steps: done,
        dt,
        finite,
    }
}

fn lcm(a: usize, b: usize) -> usize {
    let gcd = |mut x: usize, mut y: usize| {
        while y != 0 {
            (x, y) = (y, x % y);
        }
        x
    };
    a / gcd(a, b) * b
}

/// RMS distance between two configurations, m.
fn rms(a: &[Vec3], b: &[Vec3]) -> f64 {
    let s: f64 = a.iter().zip(b).map(|(x, y)| (x - y).norm_squared()).sum();
    (s / a.len() as f64).sqrt()
}

/// One row of the study.
struct Row {
    scene: &'static str,
    scene_id: &'static str,
    integrator: &'static str,
    dt: f64,
    fraction: f64,
    steps: usize,
    us_per_step: f64,
    wall_per_ns: f64,
    rms_r: f64,
    energy_kt: f64,
    stable: bool,
    critical_verlet: f64,
    critical_euler: f64,
}

/// The name of Respa with the slow models every `k` steps.
fn respa_name(k: u32) -> &'static str {
    match k {
        5 => "respa K=5",
        10 => "respa K=10",
        20 => "respa K=20",
        40 => "respa K=40",
        _ => "respa",
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let out = PathBuf::from(args.get(1).map_or("runs/work_precision", String::as_str));
    let horizon = args
        .get(2)
        .and_then(|s| s.parse::<f64>().ok())
        .unwrap_or(50.0)
        * 1e-12;
    if let Err(e) = std::fs::create_dir_all(&out) {
        eprintln!("work_precision: cannot create {}: {e}", out.display());
        std::process::exit(1);
    }
    let cases = [
        Case {
            id: "necks_100",
            name: "100 % necks",
            build: bonded,
        },
        Case {
            id: "necks_70",
            name: "70 % necks",
            build: necked,
        },
        Case {
            id: "compacted_0",
            name: "compacted, 0 % necks",
            build: compacted,
        },
    ];
    let mut rows = Vec::new();
    let mut notes = String::new();
    for case in &cases {
        let (p, sc) = (case.build)();
        let dt_vv = sc.critical_dt(&p, &VelocityVerlet);
        let dt_se = sc.critical_dt(&p, &SemiImplicitEuler);
        let n = p.len();
        let radius = p.radius.iter().sum::<f64>() / n as f64;
        let reference = run(case, &mut VelocityVerlet, dt_vv / 256.0, horizon, 1);
        let check = run(case, &mut VelocityVerlet, dt_vv / 128.0, horizon, 1);
        // The reference's own error: about this distance at first order, a third of it at second.
        let ref_error = rms(&check.pos, &reference.pos) / radius;
        let _ = writeln!(
            notes,
            "{}: critical dt {:.4e} s (Verlet), {:.4e} s (semi-implicit Euler); reference {} steps of {:.3e} s, {:.1e} r from the run at twice its dt",
            case.name, dt_vv, dt_se, reference.steps, reference.dt, ref_error
        );
        let mut dts: Vec<f64> = FRACTIONS.iter().map(|f| f * dt_vv).collect();
        dts.push(DT_PAPER);
        dts.sort_by(f64::total_cmp);
        for &dt in &dts {
            let mut integrators: Vec<(&'static str, Box<dyn Integrator>, u32)> = vec![
                ("velocity Verlet", Box::new(VelocityVerlet), 1),
                ("semi-implicit Euler", Box::new(SemiImplicitEuler), 1),
                (
                    respa_name(RESPA_K),
                    Box::new(Respa::new(RESPA_K).unwrap()),
                    RESPA_K,
                ),
            ];
            if dt == DT_PAPER {
                for k in RESPA_K_PAPER {
                    integrators.push((respa_name(k), Box::new(Respa::new(k).unwrap()), k));
                }
            }
            for (name, mut integrator, outer) in integrators {
                let r = run(case, integrator.as_mut(), dt, horizon, outer as usize);
                let rms_r = if r.finite {
                    rms(&r.pos, &reference.pos) / radius
                } else {
                    f64::INFINITY
                };
                // Unstable: non-finite, ending a radius away from the reference,
                // or gaining more than kT per particle of spurious energy.
                let stable = r.finite && rms_r < 1.0 && r.energy_error < KT * n as f64;
                let row = Row {
                    scene: case.name,
                    scene_id: case.id,
                    integrator: name,
                    dt: r.dt,
                    fraction: r.dt / dt_vv,
                    steps: r.steps,
                    us_per_step: r.wall / r.steps as f64 * 1e6,
                    wall_per_ns: r.wall / (r.steps as f64 * r.dt) * 1e-9,
                    rms_r,
                    energy_kt: r.energy_error / KT,
                    stable,
                    critical_verlet: dt_vv,
                    critical_euler: dt_se,
                };
                eprintln!(
                    "{:<22} {:<20} dt {:.3e} s ({:.3} critical): {:>8.2} us/step, {:>9.1} s per ns, RMS error {:.2e} r, energy error {:.2e} kT{}",
                    row.scene,
                    row.integrator,
                    row.dt,
                    row.fraction,
                    row.us_per_step,
                    row.wall_per_ns,
                    row.rms_r,
                    row.energy_kt,
                    if stable { "" } else { "  UNSTABLE" }
                );
                rows.push(row);
            }
        }
    }
    eprint!("{notes}");
    let mut csv = String::from(
        "scene,integrator,dt,dt_over_critical_verlet,steps,us_per_step,wall_s_per_simulated_ns,rms_error_over_r,energy_error_kT,stable,critical_dt_verlet,critical_dt_euler\n",
    );
    for r in &rows {
        let _ = writeln!(
            csv,
            "{},{},{:e},{:.6},{},{:.4},{:.4},{:e},{:e},{},{:e},{:e}",
            r.scene_id,
            r.integrator
                .replace(" ", "-")
                .replace('=', "")
                .to_lowercase(),
            r.dt,
            r.fraction,
            r.steps,
            r.us_per_step,
            r.wall_per_ns,
            r.rms_r,
            r.energy_kt,
            r.stable,
            r.critical_verlet,
            r.critical_euler
        );
    }
    let written = scenes::files::write_atomic(&out.join("work_precision.csv"), csv.as_bytes())
        .map_err(|e| e.to_string())
        .and_then(|()| plot(&rows, &cases, &out.join("work_precision.png")));
    match written {
        Ok(()) => eprintln!("wrote {}/work_precision.csv and .png", out.display()),
        Err(e) => {
            eprintln!("work_precision: {e}");
            std::process::exit(1);
        }
    }
}

/// One row per scene, two columns (position error, energy error) against
/// wall time per simulated ns, log-log; stable runs only.
fn plot(rows: &[Row], cases: &[Case], path: &Path) -> Result<(), String> {
    use plotters::prelude::*;
    let text = font::ensure_font();
    let tmp = path.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp, (1200, 400 * cases.len() as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let panels = root.split_evenly((cases.len(), 2));
        let colors = [
            RGBColor(31, 119, 180),
            RGBColor(255, 127, 14),
            RGBColor(44, 160, 44),
        ];
        for (k, area) in panels.iter().enumerate() {
            let case = &cases[k / 2];
            let energy = k % 2 == 1;
            let value = |r: &Row| if energy { r.energy_kt } else { r.rms_r };
            let pts: Vec<&Row> = rows
                .iter()
                .filter(|r| r.scene == case.name && r.stable && value(r) > 0.0)
                .collect();
            let span = |f: &dyn Fn(&Row) -> f64| {
                let (lo, hi) = pts
                    .iter()
                    .map(|r| f(r))
                    .fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
                if lo.is_finite() {
                    (lo / 2.0, hi * 2.0)
                } else {
                    (1e-3, 1.0)
                }
            };
            let (x_lo, x_hi) = span(&|r: &Row| r.wall_per_ns);
            let (y_lo, y_hi) = span(&value);
            let mut b = ChartBuilder::on(area);
            b.margin(15);
            if text {
                b.caption(case.name, ("sans-serif", 20))
                    .x_label_area_size(45)
                    .y_label_area_size(80);
            }
            let mut chart = b
                .build_cartesian_2d((x_lo..x_hi).log_scale(), (y_lo..y_hi).log_scale())
                .map_err(|e| e.to_string())?;
            let mut mesh = chart.configure_mesh();
            if text {
                mesh.x_desc("wall seconds per simulated ns (one core)")
                    .y_desc(if energy {
                        "energy-balance error (kT)"
                    } else {
                        "RMS position error (r)"
                    })
                    .label_style(("sans-serif", 14))
                    .y_label_formatter(&|v| format!("{v:.0e}"));
            } else {
                mesh.x_labels(0).y_labels(0);
            }
            mesh.draw().map_err(|e| e.to_string())?;
            for (c, name) in [
                "velocity Verlet",
                "semi-implicit Euler",
                respa_name(RESPA_K),
            ]
            .iter()
            .enumerate()
            {
                let series: Vec<(f64, f64)> = pts
                    .iter()
                    .filter(|r| r.integrator == *name)
                    .map(|r| (r.wall_per_ns, value(r)))
                    .collect();
                let color = colors[c];
                let s = chart
                    .draw_series(LineSeries::new(
                        series.iter().copied(),
                        color.stroke_width(2),
                    ))
                    .map_err(|e| e.to_string())?;
                if text {
                    s.label(*name).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                }
                chart
                    .draw_series(series.iter().map(|&p| Circle::new(p, 4, color.filled())))
                    .map_err(|e| e.to_string())?;
            }
            // The paper's dt, ringed (on the lines drawn).
            chart
                .draw_series(
                    pts.iter()
                        .filter(|r| (r.dt / DT_PAPER - 1.0).abs() < 1e-6)
                        .filter(|r| {
                            !r.integrator.starts_with("respa")
                                || r.integrator == respa_name(RESPA_K)
                        })
                        .map(|r| Circle::new((r.wall_per_ns, value(r)), 8, BLACK.stroke_width(2))),
                )
                .map_err(|e| e.to_string())?;
            if text {
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperRight)
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 14))
                    .draw()
                    .map_err(|e| e.to_string())?;
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    std::fs::rename(&tmp, path).map_err(|e| format!("cannot write {}: {e}", path.display()))
}
