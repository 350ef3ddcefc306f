//! Generate one aggregate and print the report or error: `one N DF KF SEED [SIGMA_G]`.
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let mut p = fractal_gen::Params::new(
        a[1].parse().unwrap(),
        a[2].parse().unwrap(),
        a[3].parse().unwrap(),
    )
    .with_seed(a[4].parse().unwrap());
    if let Some(s) = a.get(5) {
        p = p.with_lognormal(s.parse().unwrap());
    }
    let t = std::time::Instant::now();
    match fractal_gen::generate_with_report(&p) {
        Ok((agg, r)) => println!(
            "ok {:.4}s {r:?} rg/law {}",
            t.elapsed().as_secs_f64(),
            agg.radius_of_gyration()
                / fractal_gen::law_radius_of_gyration(p.n, p.df, p.kf, p.radius)
        ),
        Err(e) => println!("err {:.4}s {e}", t.elapsed().as_secs_f64()),
    }
}
