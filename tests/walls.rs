//! Particle-wall interactions (paper section 3.1: the substrate plane and
//! the tetrahedral AFM tip): bounces and rest on a plane, the closest point
//! of a triangle, one contact across the shared edge of two facets,
//! Newton's third law and the energy balance with a moving mesh, the
//! critical time step of a particle on a wall, and checkpoints of the
//! walls' state.
//!
//! Tolerances: velocity Verlet's energy error for a harmonic mode stays
//! within (omega dt)^2 / 4 of the mode energy (tests/conservation.rs), with
//! omega the stiffest frequency of the scene ([`Scene::max_pair_frequency`],
//! which counts the wall springs on a single particle). Contact events
//! (springs starting, slipping, resetting) make a balance first order:
//! within `FIRST_ORDER` omega dt of the energy, as in tests/conservation.rs.

use contact_models::wall::{hamaker_plane_force, hamaker_plane_force_raw};
use contact_models::{
    FrictionParams, Hamaker, LudingFriction, VdwParams, WallFriction, WallHamaker, WallVdwParams,
};
use dem_core::walls::{
    closest_point_triangle, contact_sphere_triangle, Linear, Region, TanhReversal,
};
use dem_core::{
    BondList, CoreError, Inertia, Integrator, PairModel, Particles, Scene, SemiImplicitEuler,
    SurfaceModel, Vec3, VelocityVerlet, Wall, WallPath, WallState, Walls,
};
use proptest::prelude::*;

const R: f64 = 14e-9;
const DT: f64 = 5e-15;
/// As in tests/conservation.rs: measured there with a margin of 3.4.
const FIRST_ORDER: f64 = 1.0 / 32.0;

fn particles(pos: Vec<Vec3>) -> Particles {
    let n = pos.len();
    Particles::new(pos, vec![R; n], 1700.0, Inertia::Solid).unwrap()
}

fn friction(f: FrictionParams) -> Box<dyn SurfaceModel> {
    Box::new(WallFriction::new(f).unwrap())
}

fn vdw(a: f64) -> Box<dyn SurfaceModel> {
    Box::new(
        WallHamaker::new(WallVdwParams {
            hamaker: a,
            ..Default::default()
        })
        .unwrap(),
    )
}

fn substrate() -> Wall {
    Wall::plane("substrate", Vec3::zeros(), Vec3::z()).unwrap()
}

/// A scene over `p` with the pair models `pair` (none: a 42 nm Verlet
/// radius all the same) and `walls` composed with `models`.
fn scene(
    p: &Particles,
    pair: Vec<Box<dyn PairModel>>,
    walls: Vec<Wall>,
    models: Vec<(Box<dyn SurfaceModel>, Vec<&str>)>,
) -> Scene {
    let mut s = Scene::new(pair, BondList::default(), 42e-9, 20, p).unwrap();
    s.set_walls(Walls::new(walls, models).unwrap()).unwrap();
    s
}

fn no_slip(mut f: FrictionParams) -> FrictionParams {
    (f.mu_t, f.mu_r, f.mu_o) = (1e9, 1e9, 1e9);
    f
}

/// The AFM tip: a tetrahedron's three lateral facets, apex down at `apex`,
/// base 60 nm above it.
fn tip(apex: Vec3) -> Wall {
    let (h, l) = (60e-9, 50e-9);
    let s3 = 3f64.sqrt() / 2.0;
    let v = vec![
        apex,
        apex + Vec3::new(l, 0.0, h),
        apex + Vec3::new(-0.5 * l, s3 * l, h),
        apex + Vec3::new(-0.5 * l, -s3 * l, h),
    ];
    Wall::mesh("tip", v, vec![[0, 1, 2], [0, 2, 3], [0, 3, 1]]).unwrap()
}

/// Largest deviation of a series from its first value.
fn worst_error(series: &[f64]) -> f64 {
    series
        .iter()
        .map(|e| (e - series[0]).abs())
        .fold(0.0, f64::max)
}

/// Test 1: a sphere released above the plane with no dashpots (friction
/// springs that never slip, Hamaker on or off) bounces, and its energy stays
/// within velocity Verlet's bound of the kinetic energy (the mode energy).
/// Head-on, so the friction springs stay unloaded and the normal spring
/// starts at zero force: the error stays second order.
#[test]
fn an_undamped_sphere_bounces_on_the_plane_and_conserves_energy() {
    for a in [0.0, 1e-19] {
        // 0.01 nm above the plane at 1 m/s; with attraction 0.2 nm above at 5 m/s.
        let (gap0, v0) = if a == 0.0 {
            (0.01e-9, 1.0)
        } else {
            (0.2e-9, 5.0)
        };
        let mut p = particles(vec![Vec3::new(0.0, 0.0, R + gap0)]);
        p.vel[0] = Vec3::new(0.0, 0.0, -v0);
        let mut models = vec![(
            friction(no_slip(FrictionParams::default().undamped())),
            vec!["substrate"],
        )];
        if a > 0.0 {
            models.push((vdw(a), vec!["substrate"]));
        }
        let mut sc = scene(&p, vec![], vec![substrate()], models);
        let omega = sc.max_pair_frequency(&p);
        let (mut energy, mut kin_max) = (vec![], 0.0f64);
        let (mut reversed, mut touched) = (false, false);
        for _ in 0..40_000 {
            let e = sc.energy(&mut p);
            assert_eq!(e.mechanical(), e.total(), "nothing is dissipated");
            energy.push(e.total());
            kin_max = kin_max.max(e.kinetic_translational + e.kinetic_rotational);
            VelocityVerlet.step(&mut p, &mut sc, DT).unwrap();
            touched |= sc.walls().unwrap().touching(0) == 1;
            reversed |= touched && p.vel[0].z > 0.0;
        }
        assert!(
            touched && reversed,
            "A = {a:e}: the sphere must hit the plane and bounce"
        );
        let bound = (omega * DT).powi(2) / 4.0 * kin_max;
        let err = worst_error(&energy);
        assert!(
            err <= bound,
            "A = {a:e}: energy error {err:e} J, bound {bound:e} J"
        );
        if a == 0.0 {
            // Elastic: it leaves at the speed it came, within the energy bound.
            let v = p.vel[0].z;
            assert!(
                (v * v - v0 * v0).abs() <= bound / kin_max,
                "leaves at {v} m/s"
            );
        }
    }
}

/// Test 2: with the paper's dashpots a sphere released on the plane comes
/// to rest at the overlap where the normal spring balances the saturated
/// adhesion of Eq. 22 at delta = h0, and the contact pushes with that force.
/// The residual oscillation decays as exp(-gamma_n t / 2m) = exp(-33) over
/// the 500 ps run, and the gap z - r rounds at 2e-24 m, 1e-10 of the 2e-14 m
/// overlap: 1e-8 relative leaves a margin of 100 over both.
#[test]
fn a_damped_sphere_comes_to_rest_where_the_spring_balances_the_adhesion() {
    // Released touching the plane, at rest: the adhesion pulls it in, and it
    // oscillates about the rest overlap without leaving the contact.
    let mut p = particles(vec![Vec3::new(0.0, 0.0, R)]);
    let models = vec![
        (friction(FrictionParams::default()), vec!["substrate"]),
        (vdw(1e-19), vec!["substrate"]),
    ];
    let mut sc = scene(&p, vec![], vec![substrate()], models);
    for _ in 0..100_000 {
        VelocityVerlet.step(&mut p, &mut sc, DT).unwrap();
    }
    let adhesion = hamaker_plane_force_raw(1e-19, R, 1e-9);
    let overlap = R - p.pos[0].z;
    let k_n = FrictionParams::default().k_n;
    assert!(
        (k_n * overlap - adhesion).abs() <= 1e-8 * adhesion,
        "k_n overlap {:e} N, adhesion {adhesion:e} N",
        k_n * overlap
    );
    assert!(p.vel[0].norm() * (k_n / p.mass[0]).sqrt().recip() <= 1e-8 * overlap);
    // The contact's push: the friction model's stored spring energy is
    // (1/2) k_n overlap^2 = (1/2) adhesion^2 / k_n, and the net force on the
    // particle (push minus adhesion) vanishes.
    let e = sc.energy(&mut p);
    let spring = e.stored.iter().find(|s| s.0 == "wall-friction").unwrap().1;
    let push = (2.0 * k_n * spring).sqrt();
    assert!(
        (push - adhesion).abs() <= 1e-8 * adhesion,
        "push {push:e} N"
    );
    assert!(
        p.force[0].norm() <= 1e-8 * adhesion,
        "net force {:?}",
        p.force[0]
    );
    assert_eq!(sc.walls().unwrap().force_on(0).z, -p.force[0].z);
}

/// Eq. 22's force along n at the sphere, from the closest point of `tri`.
fn facet_force(x: &Vec3, tri: &[Vec3; 3]) -> (Vec3, f64) {
    let c = contact_sphere_triangle(x, R, tri, f64::INFINITY).unwrap();
    (c.n * hamaker_plane_force(1e-18, R, c.gap, 1e-9), c.gap + R)
}

/// Test 4: where the face, edge and vertex regions meet, their formulas give
/// the same closest point and so the same force. The closest point is the
/// projection onto a convex set, which is 1-Lipschitz: points 2 eps apart
/// on either side of a boundary have closest points at most 2 eps apart
/// (plus round-off, 1e-15 of the 60 nm triangle). The force f(gap) n then
/// differs by at most |f'| 2 eps + f |dn|, |dn| <= 2 (2 eps) / distance,
/// with |f'| <= 2 f / gap for Eq. 22.
#[test]
fn face_edge_and_vertex_formulas_agree_where_their_regions_meet() {
    let tri = [
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(60e-9, 0.0, 5e-9),
        Vec3::new(10e-9, 50e-9, -5e-9),
    ];
    let normal = (tri[1] - tri[0]).cross(&(tri[2] - tri[0])).normalize();
    let eps = 1e-12;
    let below = -(R + 2e-9);
    for e in 0..3 {
        let (a, b) = (tri[e], tri[(e + 1) % 3]);
        let along = (b - a).normalize();
        let out = along.cross(&normal); // in-plane, away from the face
        let out = if out.dot(&(tri[(e + 2) % 3] - a)) > 0.0 {
            -out
        } else {
            out
        };
        // Face | edge: above a point inside the edge, across the plane through
        // the edge normal to the face.
        let mid = a + (b - a) * 0.37 + normal * below;
        // Edge | vertex: beyond the edge, across the plane through b normal to it.
        let end = b + out * 3e-9 + normal * below;
        for (x, d) in [(mid, out), (end, along)] {
            let (p1, p2) = (x - d * eps, x + d * eps);
            let (q1, r1) = closest_point_triangle(&p1, &tri);
            let (q2, r2) = closest_point_triangle(&p2, &tri);
            let want = if x == mid {
                (Region::Face, Region::Edge(e as u8))
            } else {
                (Region::Edge(e as u8), Region::Vertex((e as u8 + 1) % 3))
            };
            assert_eq!((r1, r2), want, "the two points straddle the boundary");
            assert!((q1 - q2).norm() <= 2.0 * eps + 1e-15 * 60e-9);
            let ((f1, d1), (f2, _)) = (facet_force(&p1, &tri), facet_force(&p2, &tri));
            let gap = d1 - R;
            let bound = f1.norm() * (2.0 / gap + 4.0 / d1) * 2.0 * eps * (1.0 + 1e-6);
            assert!((f1 - f2).norm() <= bound, "{r1:?}|{r2:?}: {f1:?} vs {f2:?}");
        }
    }
}

proptest! {
    /// The closest point lies on the triangle (barycentric coordinates in
    /// [0, 1] to round-off) and no point of a barycentric grid over the
    /// triangle is closer (to round-off, 1e-12 of the scale 1).
    #[test]
    fn the_closest_point_is_on_the_triangle_and_nothing_is_closer(
        v in proptest::array::uniform3(proptest::array::uniform3(-1.0f64..1.0)),
        x in proptest::array::uniform3(-2.0f64..2.0),
    ) {
        let tri = v.map(|c| Vec3::new(c[0], c[1], c[2]));
        let (ab, ac) = (tri[1] - tri[0], tri[2] - tri[0]);
        prop_assume!(ab.cross(&ac).norm() > 1e-3);
        let x = Vec3::new(x[0], x[1], x[2]);
        let (q, region) = closest_point_triangle(&x, &tri);
        // Barycentric coordinates of q by least squares on (ab, ac).
        let m = nalgebra::Matrix3x2::from_columns(&[ab, ac]);
        let uv = (m.transpose() * m).try_inverse().unwrap() * m.transpose() * (q - tri[0]);
        let (u, w) = (uv[0], uv[1]);
        let tol = 1e-9;
        prop_assert!(u >= -tol && w >= -tol && u + w <= 1.0 + tol, "{u} {w} {region:?}");
        prop_assert!((tri[0] + ab * u + ac * w - q).norm() <= tol);
        let d = (q - x).norm();
        let n = 40;
        for i in 0..=n {
            for j in 0..=(n - i) {
                let s = tri[0] + ab * (i as f64 / n as f64) + ac * (j as f64 / n as f64);
                prop_assert!((s - x).norm() >= d - 1e-12, "{s:?} is closer than {q:?}");
            }
        }
    }
}

/// Slope of the roof's facets.
const SLOPE: f64 = 0.01;

/// A roof of two facets meeting at the ridge x = 0 (along y), sloping down
/// at [`SLOPE`] on each side: convex, the particles above it.
fn roof() -> Wall {
    let (l, s) = (200e-9, SLOPE);
    let v = vec![
        Vec3::new(0.0, -l, 0.0),
        Vec3::new(0.0, l, 0.0),
        Vec3::new(-l, -l, -s * l),
        Vec3::new(-l, l, -s * l),
        Vec3::new(l, -l, -s * l),
        Vec3::new(l, l, -s * l),
    ];
    Wall::mesh("roof", v, vec![[0, 1, 3], [0, 3, 2], [0, 4, 5], [0, 5, 1]]).unwrap()
}

/// Test 5: a sphere held by the tip's adhesion rolls (and slips a little)
/// across the ridge of a convex two-facet mesh, without dashpots: one
/// contact throughout, one history record kept from one facet to the next
/// (the springs keep their length), a force that changes from step to step
/// only as the motion explains, and the record cleared when the sphere is
/// pulled off. The edge region spans 2 atan(0.01) of the sphere's turn
/// about the ridge, 0.28 nm of travel: 14 ps at 20 m/s.
#[test]
fn a_sphere_crosses_the_shared_edge_of_two_facets_with_one_contact() {
    // On the left facet 0.05 nm from the ridge, at rest overlap, rolling.
    let nl = Vec3::new(-SLOPE, 0.0, 1.0).normalize();
    let foot = Vec3::new(-0.05e-9, 0.0, -SLOPE * 0.05e-9);
    let mut p = particles(vec![foot + nl * (R - rest_overlap(1e-18))]);
    let v = Vec3::new(20.0, 0.0, 20.0 * SLOPE);
    p.vel[0] = v;
    p.omega[0] = nl.cross(&v) * (-1.0 / R);
    let f = FrictionParams::default().undamped();
    let models = vec![(friction(f), vec!["roof"]), (vdw(1e-18), vec!["roof"])];
    let mut sc = scene(&p, vec![], vec![roof()], models);
    sc.ensure_forces(&mut p);
    let mut last = sc.walls().unwrap().contacts()[0];
    let (mut last_f, mut last_side, mut last_spring) = (sc.walls().unwrap().force_on(0), 0, 0.0);
    let (mut sides, mut after) = ([false; 3], 0);
    while after < 200 {
        VelocityVerlet.step(&mut p, &mut sc, DT).unwrap();
        assert!(
            sc.state.step < 10_000,
            "the sphere must reach the right facet"
        );
        let w = sc.walls().unwrap();
        assert_eq!(w.contacts().len(), 1, "one contact per (particle, wall)");
        assert_eq!(w.touching(0), 1, "the sphere stays on the roof");
        let st = w.state();
        assert_eq!(st.keys, vec![[0, 0]], "one record, keyed by the wall");
        // Left facet, ridge (the edge region: x = 0 exactly), right facet.
        let c = w.contacts()[0];
        let side = if c.point.x < 0.0 {
            0
        } else if c.point.x == 0.0 {
            1
        } else {
            2
        };
        sides[side] = true;
        after += (side == 2) as u32;
        let h = &st.history;
        let spring =
            (h[0] * h[0] + h[1] * h[1] + h[2] * h[2] + h[3] * h[3] + h[4] * h[4] + h[5] * h[5])
                .sqrt();
        if side != last_side {
            // The springs change by their rates times dt per step, 1e-13 m
            // at most, against springs of 1e-11 m: a fresh record starts at 0.
            assert!(
                last_spring > 0.0 && (spring - last_spring).abs() <= 0.1 * last_spring,
                "the springs were reset at the facet change: {last_spring:e} -> {spring:e}"
            );
        }
        (last_side, last_spring) = (side, spring);
        // The force on the wall is the normal spring's k_n overlap plus the
        // tangential spring's force (static: k_t xi, xi growing by the slip
        // velocity times dt) plus the saturated adhesion (constant), along
        // a normal that turns by |dn|: from step to step it changes by at
        // most k_n |d gap| + k_t |v_slip| dt + |F| |dn|, 1.5 times for the
        // slip velocity's change within the step.
        let fw = w.force_on(0);
        let kin = (p.vel[0] + p.omega[0].cross(&(c.n * R))).norm();
        let bound =
            f.k_n * (c.gap - last.gap).abs() + f.k_t * kin * DT + fw.norm() * (c.n - last.n).norm();
        let df = (fw - last_f).norm();
        assert!(
            df <= 1.5 * bound + 1e-12 * fw.norm(),
            "force jump {df:e} N, bound {bound:e} N"
        );
        (last, last_f) = (c, fw);
    }
    assert_eq!(
        sides, [true; 3],
        "the contact went from the left facet over the ridge to the right one"
    );
    // Pulled off: the record is cleared and its spring energy dissipated.
    let before = sc.energy(&mut p);
    p.vel[0] = Vec3::new(0.0, 0.0, 200.0);
    sc.ensure_forces(&mut p);
    for _ in 0..200 {
        VelocityVerlet.step(&mut p, &mut sc, DT).unwrap();
    }
    let after = sc.energy(&mut p);
    let w = sc.walls().unwrap();
    assert!(w.touching(0) == 0 && w.contacts()[0].gap > 0.0);
    assert!(w.state().keys.is_empty() && w.state().history.is_empty());
    let diss = |e: &dem_core::EnergyReport| e.dissipated.iter().map(|d| d.1).sum::<f64>();
    assert!(
        diss(&after) > diss(&before),
        "the spring's energy went to the dissipated work"
    );
}

/// Rest overlap of a sphere on a wall of Hamaker constant `a`: where the
/// normal spring balances the saturated adhesion, m.
fn rest_overlap(a: f64) -> f64 {
    hamaker_plane_force_raw(a, R, 1e-9) / FrictionParams::default().k_n
}

/// Particles resting on the three facets of a tip near its apex, and one
/// resting on the substrate 0.6 nm under the apex. The tip moves down at
/// 5 m/s (its particles with it), reverses at 200 ps after a descent of
/// 0.83 nm: the substrate's particle jumps to the tip (whose A is ten
/// times the substrate's), is pressed back onto the substrate from 130 to
/// 270 ps, and is pulled off with the tip.
fn tip_scene() -> (Particles, Scene) {
    let apex = Vec3::new(0.0, 0.0, 2.0 * R + 0.6e-9);
    let t = tip(apex);
    let dem_core::walls::Shape::Mesh {
        vertices,
        triangles,
    } = t.shape().clone()
    else {
        unreachable!()
    };
    let path = TanhReversal {
        direction: Vec3::z(),
        speed: 5.0,
        sharpness: 2e10,
        reversal: 2e-10,
    };
    let mut pos = vec![Vec3::new(0.0, 0.0, R - rest_overlap(1e-19))];
    for tr in &triangles {
        let [a, b, c] = tr.map(|v| vertices[v as usize]);
        // (b - a) x (c - a) points into the tip for these facets.
        let inward = (b - a).cross(&(c - a)).normalize();
        let foot = a + ((a + b + c) / 3.0 - a) * 0.4;
        pos.push(foot - inward * (R - rest_overlap(1e-18)));
    }
    let mut p = particles(pos);
    for v in &mut p.vel[1..] {
        *v = path.velocity(0.0);
    }
    p.omega[2] = Vec3::new(3e8, -1e8, 2e8);
    let pair: Vec<Box<dyn PairModel>> = vec![
        Box::new(LudingFriction::new(FrictionParams::default()).unwrap()),
        Box::new(Hamaker::new(VdwParams::default()).unwrap()),
    ];
    let models = vec![
        (vdw(1e-19), vec!["substrate"]),
        (vdw(1e-18), vec!["tip"]),
        (
            friction(FrictionParams::default()),
            vec!["substrate", "tip"],
        ),
    ];
    let tip = t.with_path(path);
    let sc = scene(&p, pair, vec![substrate(), tip], models);
    (p, sc)
}

/// Test 6: the forces the walls receive are minus those on the particles,
/// and their torques balance the particles' about any point, to round-off,
/// with several particles on a moving tip: the scene's pair forces cancel
/// among themselves, so the walls' loads and the particles' forces sum to zero.
#[test]
fn walls_receive_minus_the_forces_and_torques_of_their_particles() {
    let (mut p, mut sc) = tip_scene();
    for _ in 0..40_000 {
        VelocityVerlet.step(&mut p, &mut sc, DT).unwrap();
    }
    let w = sc.walls().unwrap();
    assert!(w.touching(1) >= 3, "{} particles on the tip", w.touching(1));
    assert!(w.touching(0) >= 1);
    let o = Vec3::new(3e-9, -7e-9, 11e-9);
    let (mut f, mut t, mut scale_f, mut scale_t) = (Vec3::zeros(), Vec3::zeros(), 0.0, 0.0);
    for i in 0..p.len() {
        f += p.force[i];
        t += (p.pos[i] - o).cross(&p.force[i]) + p.torque[i];
        scale_f += p.force[i].norm();
        scale_t += (p.pos[i] - o).norm() * p.force[i].norm() + p.torque[i].norm();
    }
    for k in 0..2 {
        let (fw, tw) = (w.force_on(k), w.torque_on(k));
        f += fw;
        t += tw + (w.reference_point(k) - o).cross(&fw);
        scale_f += fw.norm();
        scale_t += tw.norm() + (w.reference_point(k) - o).norm() * fw.norm();
    }
    // Sums of a dozen terms: a few ulps of the largest.
    assert!(
        f.norm() <= 1e-14 * scale_f,
        "net force {f:?} of {scale_f:e}"
    );
    assert!(
        t.norm() <= 1e-14 * scale_t,
        "net torque {t:?} of {scale_t:e}"
    );
    // The tip's reference point is its vertices' centroid, and it moved
    // with its path, as its vertices did.
    let vs = w.vertices(1);
    let centroid = vs.iter().sum::<Vec3>() / 4.0;
    assert!((w.reference_point(1) - centroid).norm() <= 1e-15 * centroid.norm());
    let off = w.offset(1);
    assert!(off.z < 0.0 && off.x == 0.0 && off.y == 0.0, "{off:?}");
    assert_eq!(
        w.vertices(1)[0],
        Vec3::new(0.0, 0.0, 2.0 * R + 0.6e-9) + off
    );
}

/// The tip scene for `steps` steps of `dt`: its balance (mechanical plus
/// dissipated minus the walls' work) at every 20th step, the largest
/// magnitude of the mechanical energy, the scene's stiffest frequency and
/// the walls' work at the end.
fn tip_balance(dt: f64, steps: usize) -> (Vec<f64>, f64, f64, f64) {
    let (mut p, mut sc) = tip_scene();
    let omega = sc.max_pair_frequency(&p);
    let (mut total, mut scale) = (vec![], 0.0f64);
    for s in 0..=steps {
        if s % 20 == 0 {
            let e = sc.energy(&mut p);
            total.push(e.total());
            scale = scale.max(e.mechanical().abs());
        }
        if s < steps {
            VelocityVerlet.step(&mut p, &mut sc, dt).unwrap();
        }
    }
    (total, scale, omega, sc.walls().unwrap().work())
}

/// Test 7: a tip that presses a particle onto the substrate and pulls it
/// off, with every dashpot and friction on: the work the tip does (8e-18 J)
/// equals the mechanical energy gained plus the work dissipated, to first
/// order (contact events), the error shrinking with the step (measured: 7e-23
/// J at 5 fs, 0.39 of it at 2.5 fs). The bound is far below the work, so a
/// balance without it fails.
#[test]
fn a_moving_tip_balances_its_work_with_energy_and_dissipation() {
    let (t1, scale, omega, work) = tip_balance(DT, 100_000);
    let (t2, _, _, _) = tip_balance(0.5 * DT, 200_000);
    let (e1, e2) = (worst_error(&t1), worst_error(&t2));
    let bound = FIRST_ORDER * omega * DT * scale;
    assert!(
        bound < 1e-2 * work.abs(),
        "bound {bound:e} J, work {work:e} J"
    );
    assert!(e1 <= bound, "balance error {e1:e} J, bound {bound:e} J");
    assert!(
        e2 <= 0.6 * e1 + 1e-12 * scale,
        "no convergence: {e1:e} J at dt, {e2:e} J at dt/2"
    );
}

/// A sphere resting on the plane at the overlap where the normal spring
/// balances the adhesion, sliding and spinning, friction without slip
/// (`damped`: the paper's dashpots or none).
fn resting_sphere(damped: bool) -> (Particles, Scene) {
    let f = no_slip(FrictionParams::default());
    let f = if damped { f } else { f.undamped() };
    let overlap = hamaker_plane_force_raw(1e-19, R, 1e-9) / f.k_n;
    let mut p = particles(vec![Vec3::new(0.0, 0.0, R - overlap)]);
    p.vel[0] = Vec3::new(0.2, -0.1, 0.0);
    p.omega[0] = Vec3::new(1e7, 2e7, -3e7);
    let models = vec![
        (friction(f), vec!["substrate"]),
        (vdw(1e-19), vec!["substrate"]),
    ];
    let sc = scene(&p, vec![], vec![substrate()], models);
    (p, sc)
}

/// Whether 4,000 steps of `dt` keep the sphere's speed and spin bounded (a
/// stable run keeps its initial kinetic energy, 0.05 m^2/s^2 of translation
/// and 5e-3 of spin per unit mass; a blow-up grows by orders of magnitude).
fn stays_bounded(int: &mut dyn Integrator, damped: bool, dt: f64) -> bool {
    let (mut p, mut sc) = resting_sphere(damped);
    for _ in 0..4000 {
        if int.step(&mut p, &mut sc, dt).is_err() {
            return false;
        }
        let (v, w) = (p.vel[0].norm(), p.omega[0].norm() * R);
        if !(v < 10.0 && w < 10.0) {
            return false;
        }
    }
    true
}

/// Test 8: the critical time step counts the wall springs: a sphere on a
/// wall is stable just below it and blows up just above it. Undamped, the
/// estimate is the exact limit of the coupled tangential-rolling mode (the
/// lever r + gap/2 differs from r by 1e-12).
#[test]
fn a_sphere_on_a_wall_is_stable_below_the_critical_dt_and_not_above() {
    for damped in [false, true] {
        let integrators: [Box<dyn Integrator>; 2] =
            [Box::new(VelocityVerlet), Box::new(SemiImplicitEuler)];
        for mut int in integrators {
            let (p, sc) = resting_sphere(damped);
            let dc = sc.critical_dt(&p, int.as_ref());
            assert!(dc.is_finite() && dc > 0.0);
            for (factor, stable) in [(0.9, true), (1.2, false)] {
                assert_eq!(
                    stays_bounded(int.as_mut(), damped, factor * dc),
                    stable,
                    "{} at {factor} x {dc:e} s (damped: {damped})",
                    int.name()
                );
            }
        }
    }
}

/// Test 9: the walls' state restores to the same bits mid-run, and damaged
/// states are refused with the scene left as it was.
#[test]
fn wall_state_restores_to_the_same_bits_and_damaged_states_are_refused() {
    let (mut p, mut sc) = tip_scene();
    for _ in 0..30_000 {
        VelocityVerlet.step(&mut p, &mut sc, DT).unwrap();
    }
    let (saved_p, saved_s) = (p.clone(), sc.state.clone());
    let saved_w = sc.wall_state().unwrap().clone();
    assert!(!saved_w.keys.is_empty(), "contacts carry history");
    let saved_e = sc.energy(&mut p).total();
    let run = |p: &mut Particles, sc: &mut Scene| {
        for _ in 0..10_000 {
            VelocityVerlet.step(p, sc, DT).unwrap();
        }
        let e = sc.energy(p);
        let w = sc.walls().unwrap();
        (p.pos.clone(), w.force_on(1), e.total(), w.state().clone())
    };
    let want = run(&mut p, &mut sc);
    let (_, mut sc2) = tip_scene();
    let mut p2 = saved_p.clone();
    sc2.restore(saved_s, &p2).unwrap();
    sc2.restore_walls(saved_w.clone(), &p2).unwrap();
    // The energy right after the restore (the walls' geometry found again).
    assert_eq!(sc2.energy(&mut p2).total().to_bits(), saved_e.to_bits());
    let got = run(&mut p2, &mut sc2);
    assert_eq!(got.0, want.0, "positions");
    assert_eq!(got.1, want.1, "tip force");
    assert_eq!(got.2.to_bits(), want.2.to_bits(), "energy balance");
    assert_eq!(got.3, want.3, "wall state");

    type Damage = fn(&mut WallState);
    let cases: [(&str, Damage); 7] = [
        ("out of order", |s| s.keys.reverse()),
        ("is not (particle < 4", |s| {
            let last = s.keys.len() - 1;
            s.keys[last][0] = 9
        }),
        ("values for", |s| {
            s.history.pop();
        }),
        ("values per record", |s| s.width = 3),
        ("entries for 3", |s| s.dissipated.push(0.0)),
        ("entries for 2", |s| s.loads.pop().map(|_| ()).unwrap()),
        ("not all finite", |s| s.history[0] = f64::NAN),
    ];
    let mut damaged_keys = saved_w.clone();
    if damaged_keys.keys.len() < 2 {
        damaged_keys.keys.push([3, 1]);
        damaged_keys.history.extend(vec![0.0; damaged_keys.width]);
    }
    let before = sc2.wall_state().unwrap().clone();
    for (needle, damage) in cases {
        let mut st = damaged_keys.clone();
        damage(&mut st);
        let e = sc2.restore_walls(st, &p2).unwrap_err().to_string();
        assert!(e.contains(needle), "{needle:?} not in {e:?}");
    }
    assert_eq!(
        sc2.wall_state().unwrap(),
        &before,
        "a refused state leaves the scene as it was"
    );
    let mut bare = Scene::new(vec![], BondList::default(), 42e-9, 20, &p2).unwrap();
    assert!(matches!(
        bare.restore_walls(saved_w, &p2),
        Err(CoreError::BadState { .. })
    ));
    // Composition errors name the wall.
    let e = Walls::new(vec![substrate()], vec![(vdw(1e-19), vec!["tip"])]).unwrap_err();
    assert!(e.to_string().contains("`tip`"), "{e}");
    let e = Walls::new(vec![substrate(), substrate()], vec![]).unwrap_err();
    assert!(e.to_string().contains("two walls"), "{e}");
    let moving = substrate().with_path(Linear {
        velocity: Vec3::new(0.0, 0.0, f64::NAN),
    });
    let e = bare
        .set_walls(Walls::new(vec![moving], vec![]).unwrap())
        .unwrap_err();
    assert!(e.to_string().contains("not finite"), "{e}");
    let e = Wall::mesh("m", vec![Vec3::zeros(); 3], vec![[0, 1, 2]]).unwrap_err();
    assert!(e.to_string().contains("no area"), "{e}");
}

/// Every (particle, wall) pair within range is found at every step, though
/// the candidates are searched only when something has moved half the
/// skin: against a search of all pairs at each step, with a cloud of slow
/// particles (3 m/s: they move 0.1 nm over the run) and a tip crossing it
/// at 1,000 m/s, 40 nm over the run, so that the tip's motion alone calls
/// for the searches (half the 4 nm skin is 2 ps, 400 steps).
#[test]
fn wall_pairs_in_range_are_found_at_every_step_between_searches() {
    use dem_core::walls::{contact_sphere_plane, Contact, Shape};
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let pos: Vec<Vec3> = (0..60)
        .map(|k| {
            let (a, b) = ((k % 8) as f64, (k / 8) as f64);
            Vec3::new(
                a * 35e-9 - 120e-9,
                b * 35e-9 - 120e-9,
                rng.random_range(16e-9..90e-9),
            )
        })
        .collect();
    let mut p = particles(pos);
    for v in &mut p.vel {
        *v = Vec3::new(
            rng.random_range(-3.0..3.0),
            rng.random_range(-3.0..3.0),
            rng.random_range(-3.0..3.0),
        );
    }
    let path = Linear {
        velocity: Vec3::new(60.0, 0.0, -1000.0),
    };
    let tip = tip(Vec3::new(5e-9, -3e-9, 100e-9)).with_path(path);
    // A horizontal plate, whose boxes are as tight as its facets: only the
    // searches the wall's motion calls for find the particles it nears.
    let (h, l) = (100e-9, 150e-9);
    let corners = vec![
        Vec3::new(-l, -l, h),
        Vec3::new(l, -l, h),
        Vec3::new(l, l, h),
        Vec3::new(-l, l, h),
    ];
    let plate = Wall::mesh("plate", corners, vec![[0, 2, 1], [0, 3, 2]])
        .unwrap()
        .with_path(path);
    // Pair attraction only: its range, 2 r + 10 nm, leaves a 4 nm skin.
    let pair: Vec<Box<dyn PairModel>> = vec![Box::new(Hamaker::new(VdwParams::default()).unwrap())];
    let models = vec![(vdw(1e-19), vec!["substrate", "tip", "plate"])];
    let mut sc = scene(&p, pair, vec![substrate(), tip, plate], models);
    assert!((sc.state.neighbors.skin - 4e-9).abs() < 1e-15);
    let cut = WallVdwParams::default().cutoff_gap;
    let (mut found, mut moving) = (0, [0; 3]);
    for _ in 0..8000 {
        VelocityVerlet.step(&mut p, &mut sc, DT).unwrap();
        let w = sc.walls().unwrap();
        let mut all = vec![];
        for i in 0..p.len() {
            for (k, wall) in w.walls().iter().enumerate() {
                let x = p.pos[i] - w.offset(k);
                let c: Option<Contact> = match wall.shape() {
                    Shape::Plane { point, normal } => {
                        contact_sphere_plane(&x, R, point, normal, cut)
                    }
                    Shape::Mesh {
                        vertices,
                        triangles,
                    } => triangles
                        .iter()
                        .filter_map(|t| {
                            contact_sphere_triangle(&x, R, &t.map(|v| vertices[v as usize]), cut)
                        })
                        .fold(None, |b: Option<Contact>, c| match b {
                            Some(b) if b.gap <= c.gap => Some(b),
                            _ => Some(c),
                        }),
                };
                if let Some(c) = c {
                    all.push((i as u32, k as u32, c.gap.to_bits()));
                }
            }
        }
        let got: Vec<_> = w
            .contacts()
            .iter()
            .map(|c| (c.i, c.wall, c.gap.to_bits()))
            .collect();
        assert_eq!(got, all, "step {}", sc.state.step);
        found += all.len();
        for c in &all {
            moving[c.1 as usize] += 1;
        }
    }
    assert!(
        found > 1000 && moving[1] > 100 && moving[2] > 100,
        "{found} pairs in range, {moving:?} with each wall"
    );
}
