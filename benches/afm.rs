//! One integration step of the AFM scenes at N = 150 (issue 19 performance),
//! built by the scene library as `soot deposit` and `soot indent` build them:
//! `deposit`, the default aggregate landing on the substrate (bonds,
//! friction, van der Waals, the substrate wall; semi-implicit Euler);
//! `indent`, the deposited aggregate (benches/data/deposited_n150.csv, the
//! final state of `soot deposit --until-steady`) under the tip, with the
//! force filtered at every step as the run does; and each again without its
//! walls (the same pair models over the same particles): what the surfaces add.
//!
//! Every timed step starts from within 2,000 steps of a warmed-up state (the
//! aggregate on the substrate, the tip adhered), restored untimed every
//! 2,000 steps, as in benches/step.rs.
//!
//! Run: `cargo bench --bench afm`. Results in docs/PERFORMANCE.md.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dem_core::{Integrator, Particles, Scene};
use scenes::runner::{Recipe, SceneConfig};
use std::time::{Duration, Instant};

/// Steps between restores of the warmed-up state.
const CHUNK: u64 = 2000;

/// A scene ready to step: particles, scene, integrator, dt, and the observer after each step.
struct Stepper<R: Recipe> {
    cfg: R::Config,
    p: Particles,
    sc: Scene,
    state: R::State,
    integ: Box<dyn Integrator>,
    dt: f64,
}

impl<R: Recipe> Stepper<R> {
    fn new(cfg: R::Config, warm: u64) -> Self {
        let s = R::setup(&cfg).expect("the scene builds");
        let integ = R::integrator(&cfg).expect("an integrator");
        let mut cfg = cfg;
        cfg.settle_dt(s.scene.critical_dt(&s.particles, integ.as_ref()));
        let dt = cfg.dt();
        let mut st = Self {
            p: s.particles,
            sc: s.scene,
            state: s.state,
            integ,
            dt,
            cfg,
        };
        st.sc.ensure_forces(&mut st.p);
        R::started(&st.cfg, &mut st.state, &st.p, &st.sc);
        for _ in 0..warm {
            st.step();
        }
        st
    }

    #[inline]
    fn step(&mut self) {
        self.integ.step(&mut self.p, &mut self.sc, self.dt).unwrap();
        let step = self.sc.state.step;
        R::after_step(&self.cfg, &mut self.state, &self.p, &self.sc, step);
    }

    /// `iters` steps from the current state, restored every [`CHUNK`] steps.
    fn time(&mut self, iters: u64, walls: bool) -> Duration {
        let (p0, s0, st0) = (self.p.clone(), self.sc.state.clone(), self.state.clone());
        let w0 = self.sc.wall_state().cloned();
        let (mut total, mut done) = (Duration::ZERO, 0);
        while done < iters {
            let m = CHUNK.min(iters - done);
            let t = Instant::now();
            for _ in 0..m {
                self.step();
            }
            total += t.elapsed();
            done += m;
            self.p = p0.clone();
            self.sc.restore(s0.clone(), &self.p).unwrap();
            if walls {
                self.sc.restore_walls(w0.clone().unwrap(), &self.p).unwrap();
            }
            self.state = st0.clone();
        }
        total
    }

    /// The same particles, bonds and pair models, without walls.
    fn without_walls(&self, pair: &scenes::deposit::PairModels) -> Stepper<R> {
        let mut p = self.p.clone();
        let bonds = self.sc.state.bonds.clone();
        let models =
            scenes::deposit::pair_models(pair.friction, pair.bond, pair.vdw, !bonds.is_empty())
                .expect("valid models");
        let nl = pair.neighbor_list;
        let mut sc = Scene::new(models, bonds, nl.verlet_radius, nl.update_period, &p).unwrap();
        sc.ensure_forces(&mut p);
        Stepper {
            cfg: self.cfg.clone(),
            p,
            sc,
            state: self.state.clone(),
            integ: R::integrator(&self.cfg).unwrap(),
            dt: self.dt,
        }
    }
}

fn bench_afm(c: &mut Criterion) {
    let mut g = c.benchmark_group("afm");
    g.throughput(Throughput::Elements(150));
    // On the substrate, turning onto its last anchor: 8e-8 s after the drop.
    let mut dep =
        Stepper::<scenes::deposit::Deposit>::new(scenes::deposit::Config::default(), 1_900_000);
    g.bench_function("n150_deposit", |b| b.iter_custom(|n| dep.time(n, true)));
    let c = &dep.cfg;
    let mut bare = dep.without_walls(&scenes::deposit::PairModels {
        friction: &c.friction,
        bond: &c.bond,
        vdw: &c.vdw,
        neighbor_list: &c.neighbor_list,
    });
    g.bench_function("n150_deposit_without_walls", |b| {
        b.iter_custom(|n| bare.time(n, false))
    });
    let mut indent_cfg = scenes::indent::Config::default();
    indent_cfg.aggregate.file = Some(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/data/deposited_n150.csv"),
    );
    // The tip adhered: 1e-8 s in (contact at about 5e-9 s).
    let mut ind = Stepper::<scenes::indent::Indent>::new(indent_cfg, 238_000);
    g.bench_function("n150_indent", |b| b.iter_custom(|n| ind.time(n, true)));
    let c = &ind.cfg;
    let mut bare = ind.without_walls(&scenes::deposit::PairModels {
        friction: &c.friction,
        bond: &c.bond,
        vdw: &c.vdw,
        neighbor_list: &c.neighbor_list,
    });
    g.bench_function("n150_indent_without_walls", |b| {
        b.iter_custom(|n| bare.time(n, false))
    });
    eprintln!(
        "deposit: dt = {:e} s, {} bonds, {} contacts, {} on the substrate; indent: dt = {:e} s, {} bonds, {} contacts, {} on the tip",
        dep.dt,
        dep.sc.state.bonds.len(),
        dep.sc.contact_count(),
        dep.sc.walls().unwrap().touching(0),
        ind.dt,
        ind.sc.state.bonds.len(),
        ind.sc.contact_count(),
        ind.sc.walls().unwrap().touching(1),
    );
    g.finish();
}

criterion_group!(benches, bench_afm);
criterion_main!(benches);
