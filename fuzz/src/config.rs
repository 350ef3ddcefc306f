//! The configuration readers of the three scenes (`scenes::restructure`,
//! `scenes::deposit` and `scenes::indent::parse_toml`, then `resolve`) on
//! arbitrary bytes.
//!
//! An input is the text of a configuration file (bytes that are not UTF-8
//! are replaced by U+FFFD, as a lossy reader would), read by all three
//! scenes, so that a real file seeds the corpus as it is and every input
//! reaches every reader. The file is `runs/fuzz.toml`, so that relative paths
//! in it are made relative to its directory. Whatever comes back must hold:
//!
//! * an error of the reader: one line, `runs/fuzz.toml: ...` or
//!   `runs/fuzz.toml:LINE:COLUMN: ...` with a line of the text;
//! * an error of `resolve`: one line that starts with the key it names
//!   (`section.key`);
//! * an accepted configuration: the scalars `resolve` checks are finite and
//!   in their documented ranges; its TOML (`SceneConfig::to_toml`, what
//!   `--print-config` prints and a run's `config.toml` holds) reads back,
//!   through `toml::from_str` and `resolve` as `--resume` reads it, to the
//!   same configuration (the same TOML where a NaN makes `==` fail); and its
//!   models and walls, built over two touching particles as `setup` builds
//!   them, are built or refused with a one-line input error, as is its
//!   critical time step.

use scenes::config::{check_fraction, nonneg, positive, FileExtras};
use scenes::deposit::Deposit;
use scenes::indent::Indent;
use scenes::restructure::Restructure;
use scenes::runner::{Recipe, SceneConfig};
use scenes::SceneError;
use std::path::Path;

/// The name of the file in messages.
pub const PATH: &str = "runs/fuzz.toml";

/// A scene's reader, its documented invariants and the state its models are
/// rebuilt with.
pub trait Reader: Recipe {
    /// `scenes::SCENE::parse_toml`.
    fn parse(text: &str, path: &Path) -> Result<(Self::Config, FileExtras), String>;
    /// What `resolve` promises of an accepted configuration (panics if not).
    fn invariants(cfg: &Self::Config);
    /// The scene's part of `setup` over two particles: the scene built, or an input error.
    fn build(cfg: &Self::Config) -> Result<(), SceneError>;
}

fn ok(r: Result<(), String>) {
    if let Err(e) = r {
        panic!("resolve accepted {e}");
    }
}

/// The invariants every scene shares: time, particles, list, guard, output.
fn shared(section: &str, dt: f64, duration: f64, total: u64, c: &Shared) {
    ok(positive(&format!("{section}.dt"), dt));
    ok(positive(&format!("{section}.duration"), duration));
    assert!(
        dt <= duration,
        "{section}: dt {dt:e} > duration {duration:e}"
    );
    assert!(total >= 1 && total as f64 <= 1e15 + 1.0, "{total} steps");
    ok(positive("particle.radius", c.particle.radius));
    ok(positive("particle.density", c.particle.density));
    ok(positive(
        "neighbor_list.verlet_radius",
        c.neighbor_list.verlet_radius,
    ));
    assert!(c.neighbor_list.update_period >= 1);
    ok(nonneg("analysis.neighbor_gap", c.analysis.neighbor_gap));
    assert!(c.guard.every >= 1);
    ok(positive("guard.max_speed", c.guard.max_speed));
    ok(positive("guard.max_overlap", c.guard.max_overlap));
    assert!(c.output.samples >= 1);
    assert!(c.aggregate.file.is_some() || c.aggregate.n >= 1);
}

/// The sections every scene has, borrowed.
struct Shared<'a> {
    particle: &'a scenes::config::ParticleCfg,
    neighbor_list: &'a scenes::config::NeighborCfg,
    analysis: &'a scenes::config::AnalysisCfg,
    guard: &'a scenes::config::GuardCfg,
    output: &'a scenes::config::OutputCfg,
    aggregate: &'a scenes::config::AggregateSource,
}

macro_rules! shared {
    ($c:expr) => {
        Shared {
            particle: &$c.particle,
            neighbor_list: &$c.neighbor_list,
            analysis: &$c.analysis,
            guard: &$c.guard,
            output: &$c.output,
            aggregate: &$c.aggregate,
        }
    };
}

/// Two touching particles of the configuration's radius and density, or
/// the input error `setup` gives for that radius.
fn two_particles(
    particle: &scenes::config::ParticleCfg,
    verlet_radius: f64,
) -> Result<dem_core::Particles, SceneError> {
    let r = particle.radius;
    scenes::aggregate::check_radii(&[r], verlet_radius, false, "particle.radius")?;
    let pos = vec![
        dem_core::Vec3::zeros(),
        dem_core::Vec3::new(2.0 * r, 0.0, 0.0),
    ];
    scenes::aggregate::particles(pos, vec![r, r], particle)
}

/// The integrator of `cfg` over the rebuilt `scene`: its critical time
/// step (finite or infinite, never NaN unless a parameter is) and its checks.
fn integrate<R: Recipe>(
    cfg: &R::Config,
    scene: &dem_core::Scene,
    p: &dem_core::Particles,
) -> Result<(), SceneError> {
    let integ = R::integrator(cfg)?;
    let _ = scene.critical_dt(p, integ.as_ref());
    let _ = scenes::runner::spring_critical_dt(scene, p, integ.as_ref());
    R::check_integrator(cfg, integ.as_ref(), scene, p, false)
}

impl Reader for Restructure {
    fn parse(text: &str, path: &Path) -> Result<(Self::Config, FileExtras), String> {
        scenes::restructure::parse_toml(text, path)
    }
    fn invariants(c: &Self::Config) {
        let r = &c.restructuring;
        shared(
            "restructuring",
            r.dt,
            r.duration,
            c.total_steps(),
            &shared!(c),
        );
        ok(check_fraction("restructuring.necking", r.necking));
        assert!(r.jitter.is_finite() && (0.0..=1e-3).contains(&r.jitter));
        assert!((1..=scenes::restructure::MAX_SLOW_EVERY).contains(&r.slow_every));
        assert!(r.seed <= i64::MAX as u64 && c.neck_seed() <= i64::MAX as u64);
        assert_eq!(r.neck_seed, Some(c.neck_seed()), "resolve fills neck_seed");
        ok(positive("steady.window", c.steady.window));
        ok(nonneg("steady.tol", c.steady.coordination_tolerance));
        ok(nonneg("steady.tol", c.steady.convexity_tolerance));
    }
    fn build(c: &Self::Config) -> Result<(), SceneError> {
        let p = two_particles(&c.particle, c.neighbor_list.verlet_radius)?;
        let r = &c.restructuring;
        let (bonds, _) = scenes::aggregate::necks(&p, &c.bond, r.necking, c.neck_seed())?;
        let scene = Self::rebuild(c, &p, bonds, &())?;
        integrate::<Self>(c, &scene, &p)
    }
}

fn deposition_invariants(d: &scenes::deposit::Deposition) {
    assert!(d.approach_velocity.is_finite());
    ok(nonneg("deposition.gap", d.gap));
    ok(check_fraction("deposition.necking", d.necking));
    assert!(d.seed <= i64::MAX as u64);
}

fn substrate_invariants(s: &scenes::surfaces::SubstrateCfg) {
    assert!(s.z.is_finite());
    if s.shape == scenes::surfaces::SubstrateShape::Square {
        ok(positive("substrate.side", s.side));
    }
}

impl Reader for Deposit {
    fn parse(text: &str, path: &Path) -> Result<(Self::Config, FileExtras), String> {
        scenes::deposit::parse_toml(text, path)
    }
    fn invariants(c: &Self::Config) {
        let d = &c.deposition;
        shared(
            "deposition",
            d.dt.seconds(),
            d.duration,
            c.total_steps(),
            &shared!(c),
        );
        deposition_invariants(d);
        substrate_invariants(&c.substrate);
        ok(positive("anchored.window", c.anchored.window));
        ok(nonneg("anchored.k", c.anchored.kinetic_fraction));
    }
    fn build(c: &Self::Config) -> Result<(), SceneError> {
        let p = two_particles(&c.particle, c.neighbor_list.verlet_radius)?;
        let d = &c.deposition;
        let (bonds, _) = scenes::aggregate::necks(&p, &c.bond, d.necking, d.seed)?;
        let state = scenes::deposit::State {
            walls: None,
            kinetic0: 0.0,
            first_contact: None,
            max_contacts: 0,
        };
        let scene = Self::rebuild(c, &p, bonds, &state)?;
        integrate::<Self>(c, &scene, &p)
    }
}

impl Reader for Indent {
    fn parse(text: &str, path: &Path) -> Result<(Self::Config, FileExtras), String> {
        scenes::indent::parse_toml(text, path)
    }
    fn invariants(c: &Self::Config) {
        let d = &c.indentation;
        shared(
            "indentation",
            d.dt.seconds(),
            d.duration,
            c.total_steps(),
            &shared!(c),
        );
        ok(check_fraction("indentation.necking", d.necking));
        ok(positive("indentation.transfer_omega0", d.transfer_omega0));
        assert!(d.force_samples >= 1);
        ok(check_fraction("indentation.peak_drop", d.peak_drop));
        ok(check_fraction(
            "indentation.load_threshold",
            d.load_threshold,
        ));
        assert!(d.seed <= i64::MAX as u64);
        assert!(!(c.aggregate.file.is_some() && d.deposited.is_some()));
        if c.depositing() {
            let dc = c.deposit_config();
            deposition_invariants(&dc.deposition);
            ok(positive("anchored.window", dc.anchored.window));
        }
        substrate_invariants(&c.substrate);
        let t = &c.tip;
        assert_eq!(t.shape, "tetrahedron");
        ok(nonneg("tip.start_gap", t.start_gap));
        ok(positive("tip.height", t.height));
        assert!(t.base.iter().flatten().all(|x| x.is_finite()));
        ok(nonneg("tip.speed", t.speed));
        ok(nonneg("tip.sharpness", t.sharpness));
        assert!(t.reversal_time.is_finite());
        ok(nonneg("vdw.h0", c.vdw.h0));
    }
    fn build(c: &Self::Config) -> Result<(), SceneError> {
        let p = two_particles(&c.particle, c.neighbor_list.verlet_radius)?;
        let d = &c.indentation;
        let (bonds, _) = scenes::aggregate::necks(&p, &c.bond, d.necking, d.seed)?;
        let (tip_vertices, tip_triangles) =
            c.tip.shape().mesh(p.pos[1], p.radius[1], c.particle.radius);
        let state = scenes::indent::State {
            walls: None,
            tip_particle: 1,
            apex_z0: tip_vertices[0].z,
            tip_vertices,
            tip_triangles,
            recorder: scenes::indent::Recorder::new(d.transfer_omega0, 0.0),
        };
        let scene = Self::rebuild(c, &p, bonds, &state)?;
        integrate::<Self>(c, &scene, &p)
    }
}

/// The line and column `:L:C: ` after the file's name in `e`, if any.
fn position(e: &str) -> Option<(usize, usize)> {
    let rest = e.strip_prefix(PATH)?.strip_prefix(':')?;
    let mut it = rest.splitn(3, ':');
    let line = it.next()?.parse().ok()?;
    let column = it.next()?.parse().ok()?;
    Some((line, column))
}

/// Whether `a` and `b` are the same configuration: equal, or (a NaN is not
/// equal to itself) printed as the same TOML.
fn same<C: SceneConfig>(a: &C, b: &C) -> bool {
    a == b || a.to_toml() == b.to_toml()
}

/// Read `text` with the scene `R` and check what comes back (panics when a
/// property fails).
pub fn check_scene<R: Reader>(text: &str) {
    let path = Path::new(PATH);
    let cfg = match R::parse(text, path) {
        Err(e) => {
            assert!(!e.contains('\n'), "{}: {e:?}", R::NAME);
            assert!(e.starts_with(PATH), "{}: {e}", R::NAME);
            let after = &e[PATH.len()..];
            if let Some((line, column)) = position(&e) {
                // An error at the end of a text that ends in a newline is on the line after it.
                let lines = text.matches('\n').count() + 1;
                assert!(
                    (1..=lines).contains(&line) && column >= 1,
                    "{e} ({lines} lines)"
                );
            } else {
                assert!(after.starts_with(": "), "{}: {e}", R::NAME);
            }
            return;
        }
        Ok((cfg, _extras)) => cfg,
    };
    let cfg = match cfg.resolve() {
        Err(e) => {
            assert!(!e.contains('\n'), "{}: {e:?}", R::NAME);
            let key = e.split([' ', ':']).next().unwrap_or("");
            assert!(key.contains('.'), "{}: names no key: {e}", R::NAME);
            return;
        }
        Ok(cfg) => cfg,
    };
    R::invariants(&cfg);
    let printed = cfg.to_toml();
    let back: R::Config = toml::from_str(&printed)
        .unwrap_or_else(|e| panic!("{}: printed config does not parse: {e}\n{printed}", R::NAME));
    let back = back
        .resolve()
        .unwrap_or_else(|e| panic!("{}: printed config refused: {e}\n{printed}", R::NAME));
    assert!(same(&back, &cfg), "{}: {back:?}\n!=\n{cfg:?}", R::NAME);
    assert_eq!(back.to_toml(), printed, "{}", R::NAME);
    if let Err(e) = R::build(&cfg) {
        assert!(e.is_input(), "{}: {e}", R::NAME);
        assert!(!e.message().contains('\n'), "{}: {e:?}", R::NAME);
    }
}

/// One input through the three scenes' readers.
pub fn check(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    check_scene::<Restructure>(&text);
    check_scene::<Deposit>(&text);
    check_scene::<Indent>(&text);
}
