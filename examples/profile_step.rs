use contact_models::*;
use dem_core::*;
fn main() {
    let a = fractal_gen::generate(
        &fractal_gen::Params::new(150, 1.8, 1.4)
            .with_seed(1)
            .with_radius(14e-9),
    )
    .unwrap();
    let p = Particles::new(a.positions.clone(), a.radii.clone(), 1700.0, Inertia::Solid).unwrap();
    let (necks, _) = select_necks(
        &p.pos,
        &p.radius,
        &NeckRule {
            fraction: 0.7,
            d_crit: 1e-9,
            acyclic: false,
            seed: 1,
        },
    )
    .unwrap();
    let bonds = BondList::from_pairs(&necks, &p.pos).unwrap();
    let models: Vec<Box<dyn PairModel>> = vec![
        Box::new(ElasticBond::new(BondParams::default()).unwrap()),
        Box::new(LudingFriction::new(FrictionParams::default()).unwrap()),
        Box::new(Hamaker::new(VdwParams::default()).unwrap()),
        Box::new(Capillary::new(CapillaryParams::default()).unwrap()),
    ];
    let mut sc = Scene::new(models, bonds, 70e-9, 20, &p).unwrap();
    let mut p = p;
    let mut vv = VelocityVerlet;
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(20000);
    let t = std::time::Instant::now();
    for _ in 0..n {
        vv.step(&mut p, &mut sc, 5e-15).unwrap();
    }
    println!(
        "{:.2} us/step, builds {}",
        t.elapsed().as_secs_f64() / n as f64 * 1e6,
        sc.state.neighbors.builds
    );
}
