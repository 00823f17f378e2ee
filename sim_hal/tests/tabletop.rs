//! The table-top world end to end: the depth camera on the annex-D and annex-E scenes (point
//! counts, reflective patches, shadows, noise, seeds), the foam's dent as the camera sees it,
//! and the arm touching the scene.

use std::f64::consts::{FRAC_PI_2, PI};
use std::rc::Rc;

use hal::force_frame::FrameLayout;
use sim_hal::arm::{ArmSpec, ArmWorld, ContactModel, DhRow, SimSensorConfig, Surface};
use sim_hal::can::{BusConfig, SimDriveConfig};
use sim_hal::tabletop::scenarios::{DEFAULT_TABLE_Z, annex_d_camera, annex_e_camera};
use sim_hal::tabletop::{
    ArmOccluder, CameraConfig, DepthCamera, DepthNoise, FoamMechanics, Hardness, HitKind,
    OPTOFORCE_TIP_RADIUS_M, Scene, SceneContact, deform_table1, explore_table1, explore_table2,
    write_ply,
};

const Z: f64 = DEFAULT_TABLE_Z;

fn camera_d(decimation: u32) -> DepthCamera {
    DepthCamera::new(
        CameraConfig {
            decimation,
            ..CameraConfig::default()
        },
        annex_d_camera(Z).expect("pose"),
    )
}

fn camera_e(decimation: u32, noise: DepthNoise) -> DepthCamera {
    DepthCamera::new(
        CameraConfig {
            decimation,
            noise,
            ..CameraConfig::default()
        },
        annex_e_camera(Z).expect("pose"),
    )
}

#[test]
fn point_counts_are_realistic() {
    let mut counts = Vec::new();
    for dec in [1, 2, 3] {
        let s = explore_table1(1, 0).expect("case");
        let n1 = camera_d(dec)
            .capture(&s.scene, None, Some(&s.crop()), 1)
            .len();
        let s = explore_table2(1, 0).expect("case");
        let n2 = camera_d(dec)
            .capture(&s.scene, None, Some(&s.crop()), 1)
            .len();
        let s = deform_table1(3, 0).expect("case");
        let n3 = camera_e(dec, DepthNoise::PRIMESENSE)
            .capture(&s.scene, None, Some(&s.crop()), 1)
            .len();
        counts.push((dec, n1, n2, n3));
    }
    eprintln!("(decimation, annex D table I, annex D table II, annex E) points: {counts:?}");
    // Annex D's P_VRS had 5 000–21 000 points, annex E's ~12 000 on 60 × 40 cm: decimation 2
    // is in that range.
    let (_, n1, n2, n3) = counts[1];
    assert!((5_000..=21_000).contains(&n1), "{n1}");
    assert!((5_000..=21_000).contains(&n2), "{n2}");
    assert!((6_000..=24_000).contains(&n3), "{n3}");
    // Full resolution has about four times as many.
    let (_, m1, _, _) = counts[0];
    assert!(m1 > 3 * n1 && m1 < 5 * n1);
}

#[test]
fn reflective_patches_return_nothing() {
    let s = explore_table1(4, 3).expect("RS1, RS2");
    let cam = camera_d(1);
    let returns = cam.capture_returns(&s.scene, None, Some(&s.crop()), 5);
    for r in &s.scene.reflective {
        let inside = |x: f64, y: f64, margin: f64| {
            r.footprint.sdf([x - r.centre[0], y - r.centre[1]]) < -margin
        };
        // No true hit inside, nor a measured point well inside (noise moves points ~mm).
        assert!(
            returns
                .iter()
                .all(|q| !inside(q.hit.point[0], q.hit.point[1], 0.0))
        );
        assert!(returns.iter().all(|q| !inside(
            f64::from(q.point[0]),
            f64::from(q.point[1]),
            0.01
        )));
        // Around it the table is seen: a 2 cm ring has many points.
        let ring = returns
            .iter()
            .filter(|q| {
                let d = r
                    .footprint
                    .sdf([q.hit.point[0] - r.centre[0], q.hit.point[1] - r.centre[1]]);
                d > 0.0 && d < 0.02
            })
            .count();
        assert!(ring > 300, "{ring}");
    }
}

#[test]
fn a_box_casts_a_shadow_and_hides_the_ball() {
    for seed in 0..4 {
        for case in [1u8, 2] {
            let s = explore_table2(case, seed).expect("case");
            let behind = &s.regions[1];
            let returns = camera_d(2).capture_returns(&s.scene, None, Some(&s.crop()), seed);
            // Nothing of the table is seen in the shadow (1 cm in from its edges).
            let in_shadow = |p: [f64; 3]| {
                (p[0] - behind.centre[0]).abs() < behind.half_extent[0] - 0.01
                    && (p[1] - behind.centre[1]).abs() < behind.half_extent[1] - 0.01
            };
            let seen = returns
                .iter()
                .filter(|q| q.hit.kind == HitKind::Table && in_shadow(q.hit.point))
                .count();
            assert_eq!(seen, 0, "case {case} seed {seed}");
            // The same area without the box is seen.
            let mut bare = s.scene.clone();
            bare.solids.clear();
            let open = camera_d(2)
                .capture_returns(&bare, None, Some(&s.crop()), seed)
                .iter()
                .filter(|q| in_shadow(q.hit.point))
                .count();
            assert!(open > 200, "{open}");
            // The hidden ball returns nothing.
            if case == 2 {
                let ball = returns
                    .iter()
                    .filter(|q| q.hit.kind == HitKind::Solid(1))
                    .count();
                assert_eq!(ball, 0, "seed {seed}");
            }
        }
    }
}

#[test]
fn the_open_box_shows_its_outside_only() {
    let s = explore_table2(3, 1).expect("case");
    let returns = camera_d(2).capture_returns(&s.scene, None, Some(&s.crop()), 1);
    // The camera sees the box's front and top; the inner face of its rear... is not there
    // (open), and the inside's bottom board is hidden under the top.
    let bottom = s.scene.solids.len() - 1;
    assert!(returns.iter().all(|q| q.hit.kind != HitKind::Solid(bottom)));
    assert!(
        returns
            .iter()
            .filter(|q| matches!(q.hit.kind, HitKind::Solid(_)))
            .count()
            > 300
    );
}

#[test]
fn noise_grows_with_range_and_is_seeded() {
    let s = Scene::new([0.0, -0.5], [0.7, 0.6], Z);
    let cam = camera_d(2);
    let returns = cam.capture_returns(&s, None, None, 11);
    // The range error: the measured point's distance from the true hit (along the ray).
    let spread = |lo: f64, hi: f64| {
        let e: Vec<f64> = returns
            .iter()
            .filter(|q| q.depth_m >= lo && q.depth_m < hi)
            .map(|q| {
                let d: f64 = (0..3)
                    .map(|k| (f64::from(q.point[k]) - q.hit.point[k]).powi(2))
                    .sum();
                d.sqrt()
            })
            .collect();
        assert!(e.len() > 500, "{lo}-{hi}: {}", e.len());
        (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt()
    };
    let (near, far) = (spread(0.7, 0.9), spread(1.2, 1.5));
    eprintln!("rms range error at depth 0.7-0.9 m {near:.5} m, 1.2-1.5 m {far:.5} m");
    assert!(far > 1.5 * near, "{near} {far}");
    // σ_z(0.8) = 1.5 mm along the axis, a little more along an off-axis ray.
    assert!(near > 1.2e-3 && near < 2.2e-3, "{near}");
    let a = cam.capture(&s, None, None, 11);
    let b = cam.capture(&s, None, None, 11);
    let c = cam.capture(&s, None, None, 12);
    assert_eq!(a, b);
    assert_eq!(a.len(), c.len());
    assert_ne!(a, c);
    // No noise: exactly on the table.
    let mut quiet = cam;
    quiet.config.noise = DepthNoise::NONE;
    let q = quiet.capture(&s, None, None, 11);
    assert!(q.iter().all(|p| (f64::from(p[2]) - Z).abs() < 1e-5));
}

#[test]
fn the_arm_is_seen_and_the_ply_is_written() {
    let s = deform_table1(1, 0).expect("case");
    let top = Z + s.scene.foams[0].thickness_m;
    let arm = ArmOccluder::annex_e([0.0, -0.5, top + 0.01], [0.0, 0.0, 1.0]);
    let returns = camera_e(2, DepthNoise::PRIMESENSE).capture_returns(
        &s.scene,
        Some(&arm),
        Some(&s.crop()),
        3,
    );
    let on_arm = returns
        .iter()
        .filter(|q| q.hit.kind == HitKind::Arm)
        .count();
    assert!(on_arm > 100, "{on_arm}");
    let dir = std::env::temp_dir().join(format!("tabletop_test_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("foam.ply");
    let pts: Vec<[f32; 3]> = returns.iter().map(|q| q.point).collect();
    write_ply(&path, &pts).expect("ply");
    // ply-rs-bw (what onboard/registration reads with) reads back the same points.
    let parser = ply_rs_bw::parser::Parser::<ply_rs_bw::ply::DefaultElement>::new();
    let mut f = std::io::BufReader::new(std::fs::File::open(&path).expect("open"));
    let ply = parser.read_ply(&mut f).expect("parse");
    let rows = ply.payload.get("vertex").expect("vertex");
    assert_eq!(rows.len(), pts.len());
    let get = |r: &ply_rs_bw::ply::DefaultElement, k: &str| match r.get(k) {
        Some(ply_rs_bw::ply::Property::Float(v)) => *v,
        other => panic!("{k}: {other:?}"),
    };
    for (r, p) in rows.iter().zip(&pts).step_by(97) {
        assert_eq!([get(r, "x"), get(r, "y"), get(r, "z")], *p);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The foam pushed with `force` N at (x, y): the contact and the noiseless clouds before and
/// during the push.
fn push(case: u8, x: f64, y: f64, force: f64) -> (f64, f64, Vec<[f32; 3]>, FoamMechanics) {
    let s = deform_table1(case, 4).expect("case");
    let r = OPTOFORCE_TIP_RADIUS_M;
    let i = s.scene.foam_at(x, y).expect("a foam");
    let m = s.scene.foams[i].mechanics().expect("not rigid");
    let top = Z + s.scene.foams[i].thickness_m;
    let depth = m.depth_for_force(r, force);
    let tip = [x, y, top + r - depth];
    // The scene's contact there is the foam's, with that force.
    let c = s.scene.contact(tip, r).expect("contact");
    assert_eq!(c.foam, Some(i));
    let f = c.stiffness_npm * c.depth_m;
    assert!((f - force).abs() < 1e-6 * force.max(1.0), "{f} {force}");
    let dented = s.scene.with_contact_indent(&c, r);
    let arm = ArmOccluder::annex_e(tip, [0.0, 0.0, 1.0]);
    let cam = camera_e(1, DepthNoise::NONE);
    let cloud: Vec<[f32; 3]> = cam
        .capture_returns(&dented, Some(&arm), Some(&s.crop()), 9)
        .iter()
        // The foam's top (not its side faces, nor the arm).
        .filter(|q| q.hit.kind != HitKind::Arm && q.hit.normal[2] > 0.3)
        .map(|q| q.point)
        .collect();
    (depth, top, cloud, m)
}

#[test]
fn the_camera_sees_the_dent_where_the_tip_pushed() {
    let (x, y) = (0.05, -0.48);
    let (depth, top, cloud, m) = push(1, x, y, 2.0);
    let lambda = m.lambda_m;
    let deepest = cloud
        .iter()
        .max_by(|a, b| (top - f64::from(a[2])).total_cmp(&(top - f64::from(b[2]))))
        .expect("points");
    let seen = top - f64::from(deepest[2]);
    eprintln!("dent {depth:.4} m (λ {lambda:.4} m), deepest seen {seen:.4} m at {deepest:?}");
    // The deepest point seen is by the tip (the stick hides the very centre) and nearly as
    // deep as the indentation.
    assert!(
        (f64::from(deepest[0]) - x).hypot(f64::from(deepest[1]) - y) < 0.02,
        "{deepest:?}"
    );
    assert!(seen > 0.6 * depth && seen <= depth + 1e-4, "{seen} {depth}");
    // Every point seen near the tip is on the model's dent profile.
    let a = FoamMechanics::contact_radius_m(OPTOFORCE_TIP_RADIUS_M, depth);
    let mut n = 0;
    for p in &cloud {
        let r = (f64::from(p[0]) - x).hypot(f64::from(p[1]) - y);
        if r < 0.05 {
            let want = top - m.dent_at(depth, a, r);
            assert!((f64::from(p[2]) - want).abs() < 2e-4, "{p:?} {want}");
            n += 1;
        }
    }
    assert!(n > 1000, "{n}");
    // Far from it the foam is flat.
    let far = cloud
        .iter()
        .filter(|p| (f64::from(p[0]) - x).hypot(f64::from(p[1]) - y) > x.abs() + 12.0 * lambda)
        .all(|p| (f64::from(p[2]) - top).abs() < 1e-5);
    assert!(far);
}

#[test]
fn a_softer_foam_dents_deeper_under_the_same_force() {
    let (x, y) = (0.05, -0.48);
    let seen = |case: u8| {
        let (depth, top, cloud, _) = push(case, x, y, 2.0);
        let ring = cloud
            .iter()
            .filter(|p| {
                let r = (f64::from(p[0]) - x).hypot(f64::from(p[1]) - y);
                (0.01..0.02).contains(&r)
            })
            .map(|p| top - f64::from(p[2]))
            .fold(0.0, f64::max);
        (depth, ring)
    };
    let (d60, r60) = seen(1);
    let (d110, r110) = seen(2);
    eprintln!("2 N: H60 {d60:.4} m (ring {r60:.4}), H110 {d110:.4} m (ring {r110:.4})");
    assert!(d60 > d110 && r60 > r110);
}

/// Kinova's DH table of config/robots/arm.toml and its home.
fn arm_spec(surface: Surface) -> ArmSpec {
    let dh = [
        (0.0, FRAC_PI_2, 0.2755, 0.0),
        (0.41, PI, 0.0, -FRAC_PI_2),
        (0.0, FRAC_PI_2, -0.0098, FRAC_PI_2),
        (0.0, FRAC_PI_2, -0.3111, 0.0),
        (0.0, FRAC_PI_2, 0.0, -PI),
        (0.0, PI, -0.2638, FRAC_PI_2),
    ];
    // The robot file's home, as written there (3.1416 is its number, not π).
    #[allow(clippy::approx_constant)]
    let home = [-1.5512, 1.6712, 1.9713, 3.1416, 2.8415, -0.0196];
    ArmSpec {
        dh: core::array::from_fn(|k| DhRow {
            a: dh[k].0,
            alpha: dh[k].1,
            d: dh[k].2,
            theta_offset: dh[k].3,
        }),
        tool_z_m: 0.05,
        drives: core::array::from_fn(|k| {
            let mut d = SimDriveConfig::new(k as u8 + 11, "j");
            d.start_rad = home[k];
            d
        }),
        sensor: SimSensorConfig {
            layout: FrameLayout::OMD,
            counts_per_n: [100.0; 3],
            period_ns: 1_000_000,
            noise_n: 0.0,
            drift_n: 0.0,
            offset_n: [0.0; 3],
            seed: 3,
        },
        surface,
        bus: BusConfig::default(),
    }
}

const FLAT: Surface = Surface {
    point: [0.0, -0.5, Z],
    normal: [0.0, 0.0, 1.0],
    stiffness_npm: 4000.0,
};

#[test]
fn the_arms_home_is_over_the_workspace() {
    let w = ArmWorld::new(arm_spec(FLAT)).expect("world");
    let tip = w.truth().tip;
    eprintln!("tip at home {tip:?}");
    assert!(
        tip[0].abs() < 0.01 && (tip[1] + 0.5).abs() < 0.01,
        "{tip:?}"
    );
    // z = 0.30 in the base frame: 15 cm above the default table top.
    assert!((tip[2] - 0.30).abs() < 0.01, "{tip:?}");
}

#[test]
fn the_arm_touches_the_scene() {
    let tip = ArmWorld::new(arm_spec(FLAT)).expect("world").truth().tip;
    let r = OPTOFORCE_TIP_RADIUS_M;
    let world = |table_z: f64, foam: bool| {
        let mut scene = Scene::new([0.0, -0.5], [0.7, 0.6], table_z);
        if foam {
            scene.add_foam([0.0, -0.5], [0.3, 0.3], 0.05, Hardness::Newtons(110.0));
        }
        let model = Rc::new(SceneContact {
            scene,
            tip_radius_m: r,
        });
        let mut w = ArmWorld::with_contact(arm_spec(FLAT), model).expect("world");
        w.advance_to(10_000_000);
        *w.truth()
    };
    // The table 2 cm below the tip: no contact.
    let t = world(tip[2] - 0.02, false);
    assert_eq!(t.force_n, [0.0; 3]);
    assert_eq!((t.depth_m, t.contact_point, t.foam), (0.0, None, None));
    // The tip 1 mm into the table: 20 N up.
    let t = world(tip[2] - r + 0.001, false);
    assert!((t.depth_m - 0.001).abs() < 1e-6, "{t:?}");
    assert!(
        (t.force_n[2] - 20.0).abs() < 0.05 && t.force_n[0].abs() < 1e-3,
        "{t:?}"
    );
    let p = t.contact_point.expect("a point");
    assert!((p[2] - (tip[2] - r + 0.001)).abs() < 1e-6);
    // On a foam: the foam is named and the force is the foam's, far below the rigid one.
    let t = world(tip[2] - r - 0.05 + 0.01, true);
    assert_eq!(t.foam, Some(0));
    assert!(t.force_n[2] > 0.0 && t.force_n[2] < 10.0, "{t:?}");
}

#[test]
fn the_plane_behaves_as_before() {
    // The plane 1 mm above the tip: new() and with_contact(plane) give the same force.
    let tip = ArmWorld::new(arm_spec(FLAT)).expect("world").truth().tip;
    let plane = Surface {
        point: [tip[0], tip[1], tip[2] + 0.001],
        ..FLAT
    };
    let mut a = ArmWorld::new(arm_spec(plane)).expect("world");
    let mut b = ArmWorld::with_contact(arm_spec(FLAT), Rc::new(plane)).expect("world");
    a.advance_to(5_000_000);
    b.advance_to(5_000_000);
    let (ta, tb) = (*a.truth(), *b.truth());
    assert!((ta.force_n[2] - 4.0).abs() < 1e-3, "{ta:?}");
    assert_eq!(ta.contact_point, None);
    for k in 0..3 {
        assert!((ta.force_n[k] - tb.force_n[k]).abs() < 1e-12);
    }
    assert!((ta.depth_m - tb.depth_m).abs() < 1e-12);
    assert!(tb.contact_point.is_some());
    // Out of contact, the plane as a model: nothing.
    assert!(FLAT.contact([0.0, -0.5, Z + 0.01]).is_none());
}
