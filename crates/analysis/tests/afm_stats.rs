//! The AFM filter (Eq. 30) against its analytic step response, and the ensemble statistics.

use analysis::*;

#[test]
fn afm_step_response_is_exact_at_every_sample() {
    let w0 = 2.0 * std::f64::consts::PI * 70e3; // a 70 kHz cantilever
    for dt in [1e-9, 1e-7, 3e-6] {
        let mut f = AfmFilter::new(w0);
        for k in 1..=2000 {
            let g = f.step(1.0, dt);
            let t = k as f64 * dt;
            let exact = 1.0 - (1.0 + w0 * t) * (-w0 * t).exp();
            assert!((g - exact).abs() < 1e-12, "dt {dt} k {k}: {g} vs {exact}");
            assert!((step_response(w0, t) - exact).abs() < 1e-15);
        }
    }
}

#[test]
fn afm_filter_series_with_nonuniform_steps() {
    let w0 = 1.0e6;
    // Step from 0 to 2 held from t = 1e-6 on; the first sample is the settled baseline.
    let times: Vec<f64> = (0..300)
        .map(|k| 1e-6 + 1e-8 * (k as f64).powf(1.3))
        .collect();
    let force: Vec<f64> = times
        .iter()
        .enumerate()
        .map(|(k, _)| if k == 0 { 0.0 } else { 2.0 })
        .collect();
    let g = afm_filter(&times, &force, w0);
    assert_eq!(g[0], 0.0);
    assert_eq!(g[1], 0.0); // force[0] = 0 held over [t0, t1)
    for k in 2..times.len() {
        let expect = 2.0 * step_response(w0, times[k] - times[1]);
        assert!((g[k] - expect).abs() < 1e-12, "{k}: {} vs {expect}", g[k]);
    }
    // A constant passes unchanged; large w0 preserves the input (Eq. 32).
    let c = afm_filter_uniform(&[3.0; 50], 1e-9, 1e5);
    assert!(c.iter().all(|&x| (x - 3.0).abs() < 1e-15));
    let fast = afm_filter_uniform(&[0.0, 1.0, 1.0, 1.0], 1.0, 1e3);
    assert!((fast[3] - 1.0).abs() < 1e-12);
}

#[test]
fn student_t_quantiles_match_tables() {
    for (df, t) in [
        (1.0, 12.706_204_736),
        (2.0, 4.302_652_730),
        (4.0, 2.776_445_105),
        (9.0, 2.262_157_163),
        (19.0, 2.093_024_054),
        (49.0, 2.009_575_237),
        (1e6, 1.959_966_0),
    ] {
        let q = student_t_quantile(0.975, df);
        assert!((q - t).abs() < 2e-7 * t, "df {df}: {q} vs {t}");
    }
    assert!((student_t_quantile(0.025, 9.0) + 2.262_157_163).abs() < 1e-6);
}

#[test]
fn summary_and_series() {
    let v = [0.81, 0.78, 0.84, 0.80, 0.82];
    let s = summarize(&v);
    let mean = 0.81;
    let sd = (v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / 4.0).sqrt();
    assert!((s.mean - mean).abs() < 1e-15 && (s.sd - sd).abs() < 1e-15);
    let h = 2.776_445_105 * sd / 5f64.sqrt();
    assert!((s.ci95_half_width - h).abs() < 1e-8 && (s.ci95_low - (mean - h)).abs() < 1e-8);
    let one = summarize(&[1.0]);
    assert_eq!(one.mean, 1.0);
    assert!(one.sd.is_nan() && one.ci95_half_width.is_nan());
    assert!(summarize(&[]).mean.is_nan());
    // Per time point; runs of different length.
    let runs = vec![vec![1.0, 2.0, 3.0], vec![3.0, 4.0], vec![2.0, 6.0, 5.0]];
    let ser = summarize_series(&runs);
    assert_eq!(ser.len(), 3);
    assert_eq!((ser[0].n, ser[0].mean), (3, 2.0));
    assert_eq!((ser[1].n, ser[1].mean), (3, 4.0));
    assert_eq!((ser[2].n, ser[2].mean), (2, 4.0));
}
