//! The aggregate a scene starts from: read from a file or generated, checked
//! for radii in a plausible unit, optionally jittered, and its necks chosen.

use crate::config::{AggregateSource, BondCfg, ParticleCfg};
use crate::runner::Source;
use crate::SceneError;
use contact_models::{select_necks, NeckRule};
use dem_core::{BondList, Particles, Vec3};

/// Primary radii a scene accepts, m: from an atom to a millimetre. Outside,
/// the radii are almost surely in the wrong unit.
pub const RADIUS_RANGE: (f64, f64) = (1e-10, 1e-3);

/// Spheres of an aggregate and where they came from.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// Centres, m.
    pub pos: Vec<Vec3>,
    /// Radii, m.
    pub radii: Vec<f64>,
    /// For the summary.
    pub source: Source,
}

/// The aggregate of `a`: its file, or one generated with `seed` and the
/// primary radius of `particle`. The radii are checked against
/// [`RADIUS_RANGE`] and against `verlet_radius` (which must exceed the
/// largest diameter, the frictional contact's range).
pub fn load(
    a: &AggregateSource,
    particle: &ParticleCfg,
    seed: u64,
    verlet_radius: f64,
) -> Result<Loaded, SceneError> {
    match &a.file {
        Some(path) => {
            let agg = analysis::io::read_aggregate(path, &a.read_options(particle.radius))
                .map_err(|e| {
                    let msg = format!("cannot read the aggregate: {e}");
                    match e.kind {
                        analysis::io::ReadErrorKind::Io(_) => SceneError::io(msg),
                        _ => SceneError::input(msg),
                    }
                })?;
            let detail = format!(
                "{} ({}, {} spheres)",
                path.display(),
                agg.detected,
                agg.positions.len()
            );
            check_radii(
                &agg.radii,
                verlet_radius,
                true,
                &format!("{} read as {}", path.display(), agg.detected),
            )?;
            Ok(Loaded {
                pos: agg.positions,
                radii: agg.radii,
                source: Source {
                    kind: "file".into(),
                    detail,
                },
            })
        }
        None => {
            let params = fractal_gen::Params::new(a.n, a.df, a.kf)
                .with_seed(seed)
                .with_radius(particle.radius);
            check_radii(&[particle.radius], verlet_radius, false, "particle.radius")?;
            let agg = fractal_gen::generate(&params)
                .map_err(|e| SceneError::input(format!("cannot generate the aggregate: {e}")))?;
            let detail = format!(
                "fractal-gen N = {}, Df = {}, kf = {}, r = {:e} m, seed {seed}",
                a.n, a.df, a.kf, particle.radius
            );
            Ok(Loaded {
                pos: agg.positions,
                radii: agg.radii,
                source: Source {
                    kind: "generated".into(),
                    detail,
                },
            })
        }
    }
}

/// The radii against [`RADIUS_RANGE`] and against the Verlet radius: errors
/// that name the radius, its unit and where it came from (`source`; `file`:
/// from a file), rather than the scene's consequences (a Verlet radius too
/// small, an absurd dt).
pub fn check_radii(
    radii: &[f64],
    verlet_radius: f64,
    file: bool,
    source: &str,
) -> Result<(), SceneError> {
    let r_max = radii.iter().copied().fold(0.0f64, f64::max);
    let r_min = radii.iter().copied().fold(f64::INFINITY, f64::min);
    let (lo, hi) = RADIUS_RANGE;
    if !(r_min >= lo && r_max <= hi) {
        let radii = if r_min == r_max {
            format!("{r_min:e} m")
        } else {
            format!("{r_min:e} to {r_max:e} m")
        };
        return Err(SceneError::input(format!(
            "the aggregate's radii ({radii}, {source}) are outside {lo:e} to {hi:e} m: a wrong \
             unit? (check [aggregate] units, or particle.radius)"
        )));
    }
    let rv = verlet_radius;
    if 2.0 * r_max >= rv {
        let unexpected = if file {
            "check the file's unit ([aggregate] units)"
        } else {
            "lower particle.radius"
        };
        return Err(SceneError::input(format!(
            "neighbor_list.verlet_radius = {rv:e} m must exceed the largest diameter, {:e} m \
             (radius {r_max:e} m, {source}): raise the Verlet radius, or if that radius is \
             unexpected, {unexpected}",
            2.0 * r_max
        )));
    }
    Ok(())
}

/// ChaCha stream of the start jitter (the generator and the neck choice use their own).
const JITTER_STREAM: u64 = 0x6a69_7474_6572;

/// Move each particle by a random vector uniform in the ball of radius
/// `fraction` times its radius, from the seeded stream [`JITTER_STREAM`].
pub fn jitter(pos: &mut [Vec3], radii: &[f64], fraction: f64, seed: u64) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(JITTER_STREAM);
    for (x, r) in pos.iter_mut().zip(radii) {
        let u = loop {
            let u = Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if u.norm_squared() <= 1.0 {
                break u;
            }
        };
        *x += u * (fraction * r);
    }
}

/// Particles of `pos` and `radii` with the material of `particle`.
pub fn particles(
    pos: Vec<Vec3>,
    radii: Vec<f64>,
    particle: &ParticleCfg,
) -> Result<Particles, SceneError> {
    Particles::new(pos, radii, particle.density, particle.inertia)
        .map_err(|e| SceneError::input(format!("invalid aggregate: {e}")))
}

/// The necks of `p`: a seeded fraction `necking` of the touching pairs
/// (surface gap below `bond.d_crit`); returns the bonds and the number of
/// candidate pairs.
pub fn necks(
    p: &Particles,
    bond: &BondCfg,
    necking: f64,
    seed: u64,
) -> Result<(BondList, usize), SceneError> {
    let rule = NeckRule {
        fraction: necking,
        d_crit: bond.d_crit,
        acyclic: bond.acyclic,
        seed,
    };
    let (necks, candidates) = select_necks(&p.pos, &p.radius, &rule)
        .map_err(|e| SceneError::input(format!("invalid parameter {e}")))?;
    let bonds =
        BondList::from_pairs(&necks, &p.pos).map_err(|e| SceneError::input(e.to_string()))?;
    Ok((bonds, candidates))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jitter_is_seeded_bounded_and_uniform_in_the_ball() {
        let n = 4000;
        let radii: Vec<f64> = (0..n).map(|k| 1e-8 * (1.0 + (k % 3) as f64)).collect();
        let at = |seed| {
            let mut pos = vec![Vec3::new(1e-7, -2e-7, 3e-7); n];
            jitter(&mut pos, &radii, 1e-3, seed);
            pos
        };
        let (a, b) = (at(5), at(6));
        assert_eq!(a, at(5));
        assert_ne!(a, b);
        let rel: Vec<f64> = a
            .iter()
            .zip(&radii)
            .map(|(x, r)| (x - Vec3::new(1e-7, -2e-7, 3e-7)).norm() / (1e-3 * r))
            .collect();
        assert!(rel.iter().all(|&u| u <= 1.0 + 1e-9));
        // Uniform in the unit ball: E|u| = 3/4, sd 0.19, so the mean of 4000 is within 0.02.
        let mean = rel.iter().sum::<f64>() / n as f64;
        assert!((mean - 0.75).abs() < 0.02, "{mean}");
    }
}
