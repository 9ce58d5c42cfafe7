//! Mesh invariants of the generated heads: counts, closedness, orientation, regions,
//! feature placement, presets and seeds.

use std::collections::HashMap;

use facecast_face::{Half, Head, Material, Region, Side, SurfaceKind};
use facecast_protocol::points::{NUM_POINTS, PointId};
use glam::Vec3;

fn heads() -> Vec<(String, Head)> {
    let mut v = vec![
        ("male".to_string(), Head::male()),
        ("female".to_string(), Head::female()),
    ];
    for seed in [1, 2, 3, 42] {
        v.push((format!("random({seed})"), Head::random(seed)));
    }
    v
}

/// Undirected edge -> number of triangles using it, over a triangle range.
fn edge_counts(tris: &[[u32; 3]]) -> HashMap<(u32, u32), u32> {
    let mut m = HashMap::new();
    for t in tris {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *m.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    m
}

fn boundary_loops(edges: &[(u32, u32)]) -> Vec<Vec<u32>> {
    let mut adj: HashMap<u32, Vec<u32>> = HashMap::new();
    for &(a, b) in edges {
        adj.entry(a).or_default().push(b);
        adj.entry(b).or_default().push(a);
    }
    let mut seen = std::collections::HashSet::new();
    let mut loops = Vec::new();
    for &start in adj.keys() {
        if seen.contains(&start) {
            continue;
        }
        let mut comp = vec![];
        let mut stack = vec![start];
        while let Some(v) = stack.pop() {
            if seen.insert(v) {
                comp.push(v);
                stack.extend(adj[&v].iter().copied());
            }
        }
        loops.push(comp);
    }
    loops
}

#[test]
fn vertex_count_in_range_and_same_topology_for_every_subject() {
    let hs = heads();
    let n = hs[0].1.vertex_count();
    for (name, h) in &hs {
        assert!(
            (2500..=3500).contains(&h.vertex_count()),
            "{name}: {} vertices",
            h.vertex_count()
        );
        assert_eq!(h.vertex_count(), n, "{name}");
        assert_eq!(h.triangles(), hs[0].1.triangles(), "{name}: topology differs");
    }
}

#[test]
fn skin_is_closed_except_eyes_mouth_and_neck() {
    for (name, h) in heads() {
        let skin = h.surfaces().iter().find(|s| s.kind == SurfaceKind::Skin).unwrap();
        let tris = &h.triangles()[skin.triangles.start as usize..skin.triangles.end as usize];
        let counts = edge_counts(tris);
        assert!(
            counts.values().all(|&c| c <= 2),
            "{name}: an edge is shared by more than two triangles"
        );
        let open: Vec<_> = counts.iter().filter(|&(_, &c)| c == 1).map(|(&e, _)| e).collect();
        let loops = boundary_loops(&open);
        assert_eq!(
            loops.len(),
            4,
            "{name}: expected 4 openings (2 eyes, mouth, neck), got {}",
            loops.len()
        );
        let lids = h.lids().unwrap();
        let lips = h.lip_lines().unwrap();
        let chin_y = h.positions()[h.feature_vertex(PointId::LowerLipCenter) as usize].y;
        let mut kinds = Vec::new();
        for l in &loops {
            let in_eye = |e: usize| {
                l.iter()
                    .all(|v| lids[e].upper_line().contains(v) || lids[e].lower_line().contains(v))
            };
            let kind = if in_eye(0) {
                "right eye"
            } else if in_eye(1) {
                "left eye"
            } else if l.iter().all(|v| lips.upper.contains(v) || lips.lower.contains(v)) {
                "mouth"
            } else if l.iter().all(|&v| h.positions()[v as usize].y > chin_y + 40.0) {
                "neck"
            } else {
                panic!(
                    "{name}: unexpected opening through {:?}",
                    h.positions()[l[0] as usize]
                );
            };
            kinds.push(kind);
        }
        kinds.sort_unstable();
        assert_eq!(kinds, ["left eye", "mouth", "neck", "right eye"], "{name}");
        // Each eye opening goes all round its lid lines (10 lid vertices) and the mouth
        // round both lip lines.
        for l in &loops {
            assert!(l.len() >= 10, "{name}: an opening of only {} vertices", l.len());
        }
    }
}

#[test]
fn eyeballs_and_mouth_cavity_are_closed_and_outward() {
    let h = Head::male();
    for s in h.surfaces().iter().filter(|s| s.kind != SurfaceKind::Skin) {
        let tris = &h.triangles()[s.triangles.start as usize..s.triangles.end as usize];
        assert!(
            edge_counts(tris).values().all(|&c| c == 2),
            "{:?} is not closed",
            s.kind
        );
        // Positive signed volume means outward winding.
        let vol: f32 = tris
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| h.positions()[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum();
        assert!(vol > 0.0, "{:?} volume {vol}", s.kind);
    }
    for e in h.eyeballs() {
        for v in e.vertices.clone() {
            let p = h.positions()[v as usize];
            assert!(((p - e.center).length() - e.radius).abs() < 1e-3);
            assert!(h.normals()[v as usize].dot(p - e.center) > 0.0);
        }
    }
}

#[test]
fn no_degenerate_triangles() {
    for (name, h) in heads() {
        for (k, t) in h.triangles().iter().enumerate() {
            assert!(
                t[0] != t[1] && t[1] != t[2] && t[0] != t[2],
                "{name}: triangle {k} repeats a vertex"
            );
            let [a, b, c] = t.map(|i| h.positions()[i as usize]);
            let area = 0.5 * (b - a).cross(c - a).length();
            assert!(area > 0.01, "{name}: triangle {k} has area {area} mm² at {a}");
        }
    }
}

#[test]
fn skin_normals_point_outward() {
    let h = Head::male();
    let p = h.positions();
    let n = h.normals();
    let skin = h
        .surfaces()
        .iter()
        .find(|s| s.kind == SurfaceKind::Skin)
        .unwrap()
        .vertices
        .clone();
    let nose_tip = skin
        .clone()
        .min_by(|&a, &b| p[a as usize].z.total_cmp(&p[b as usize].z))
        .unwrap();
    assert!(
        n[nose_tip as usize].z < -0.5,
        "nose tip normal {}",
        n[nose_tip as usize]
    );
    let crown = skin
        .clone()
        .min_by(|&a, &b| p[a as usize].y.total_cmp(&p[b as usize].y))
        .unwrap();
    assert!(n[crown as usize].y < -0.9, "crown normal {}", n[crown as usize]);
    let back = skin
        .clone()
        .max_by(|&a, &b| p[a as usize].z.total_cmp(&p[b as usize].z))
        .unwrap();
    assert!(n[back as usize].z > 0.9, "back normal {}", n[back as usize]);
    // Almost every skin normal points away from the centre of its horizontal slab of
    // the head (the crown, whose normals point up, excepted).
    let slab_centre = |y: f32| {
        let (sum, k) = skin
            .clone()
            .map(|v| p[v as usize])
            .filter(|q| (q.y - y).abs() < 8.0)
            .fold((Vec3::ZERO, 0), |(s, k), q| (s + q, k + 1));
        let c = sum / k as f32;
        Vec3::new(0.0, y, c.z)
    };
    let outward = skin
        .clone()
        .filter(|&v| {
            let q = p[v as usize];
            let radial = q - slab_centre(q.y);
            n[v as usize].dot(radial) > 0.0 || n[v as usize].y < -0.7
        })
        .count();
    assert!(
        outward as f32 > 0.95 * skin.len() as f32,
        "{outward} of {} outward",
        skin.len()
    );
}

#[test]
fn nose_tip_is_nearest_the_camera() {
    for (name, h) in heads() {
        let p = h.positions();
        let v = (0..p.len()).min_by(|&a, &b| p[a].z.total_cmp(&p[b].z)).unwrap();
        assert_eq!(
            h.regions()[v],
            Region::Nose,
            "{name}: the most forward vertex is at {}",
            p[v]
        );
    }
}

#[test]
fn origin_is_the_eye_corner_mean() {
    for (name, h) in heads() {
        assert!(h.corner_centroid(h.positions()).length() < 1e-4, "{name}");
    }
}

#[test]
fn regions_cover_every_vertex_and_hold_their_feature_vertices() {
    for (name, h) in heads() {
        assert_eq!(h.regions().len(), h.vertex_count());
        let mut count: HashMap<Region, usize> = HashMap::new();
        for &r in h.regions() {
            *count.entry(r).or_default() += 1;
        }
        for k in 0..8u8 {
            let f = h.features()[14 + k as usize];
            assert_eq!(
                h.regions()[f as usize],
                Region::Lip(k),
                "{name}: lip feature {}",
                14 + k
            );
        }
        for (e, side) in Side::BOTH.into_iter().enumerate() {
            let lids = h.lids().unwrap()[e];
            for (k, v) in lids.vertices().into_iter().enumerate() {
                assert_eq!(
                    h.regions()[v as usize],
                    Region::Eye(side, k as u8),
                    "{name}: lid vertex {k}"
                );
            }
            assert!(count[&Region::Brow(side)] > 10);
            assert!(count[&Region::Cheek(side)] > 10);
            assert_eq!(count[&Region::Eyeball(side)], h.eyeballs()[e].vertices.len());
        }
        for id in [
            PointId::RightBrowOuter,
            PointId::RightBrowMiddle,
            PointId::RightBrowInner,
        ] {
            assert_eq!(
                h.regions()[h.feature_vertex(id) as usize],
                Region::Brow(Side::Right)
            );
        }
        for id in [PointId::RightNostril, PointId::LeftNostril] {
            assert_eq!(h.regions()[h.feature_vertex(id) as usize], Region::Nose);
        }
        for r in [
            Region::Nose,
            Region::Chin,
            Region::Forehead,
            Region::Rest,
            Region::MouthInside,
        ] {
            assert!(
                count.get(&r).copied().unwrap_or(0) > 5,
                "{name}: {r:?} nearly empty"
            );
        }
    }
}

#[test]
fn features_have_the_right_materials_sides_and_layout() {
    let h = Head::male();
    let m = h.vertex_materials();
    let f = |id: PointId| h.feature_vertex(id) as usize;
    assert_eq!(m[f(PointId::RightPupil)], Material::Pupil);
    assert_eq!(m[f(PointId::LeftPupil)], Material::Pupil);
    assert_eq!(m[f(PointId::LeftNostril)], Material::Nostril);
    assert_eq!(m[f(PointId::LeftBrowMiddle)], Material::Brow);
    assert_eq!(m[f(PointId::UpperLipCenter)], Material::Lip);
    assert_eq!(m[f(PointId::LowerLipCenter)], Material::Lip);
    for id in [
        PointId::UpperLipLeft,
        PointId::UpperLipCenter,
        PointId::UpperLipRight,
    ] {
        assert_eq!(h.lip_halves()[f(id)], Half::Upper);
    }
    for id in [
        PointId::LowerLipLeft,
        PointId::LowerLipCenter,
        PointId::LowerLipRight,
    ] {
        assert_eq!(h.lip_halves()[f(id)], Half::Lower);
    }
    for l in h.lids().unwrap() {
        assert!(l.upper.iter().all(|&v| h.lid_halves()[v as usize] == Half::Upper));
        assert!(l.lower.iter().all(|&v| h.lid_halves()[v as usize] == Half::Lower));
    }
    let p = h.feature_layout().map(Vec3::from);
    // Right is the subject's right: image left, negative x; y down.
    for (r, l) in [
        (0, 5),
        (1, 4),
        (2, 3),
        (6, 9),
        (7, 8),
        (10, 11),
        (12, 13),
        (14, 18),
        (15, 17),
        (21, 19),
    ] {
        assert!(p[r].x < -1.0 && p[l].x > 1.0, "points {r}, {l}");
        assert!(
            (p[r].x + p[l].x).abs() < 0.5 && (p[r].y - p[l].y).abs() < 0.5,
            "symmetry {r}, {l}"
        );
    }
    assert!(p[1].y < p[6].y && p[6].y.abs() < 3.0 && p[12].y > 30.0 && p[16].y < p[20].y);
    // Triangle materials: some of each that a renderer needs.
    for mat in Material::ALL {
        assert!(h.triangle_materials().contains(&mat), "no {mat:?} triangles");
    }
    assert_eq!(NUM_POINTS, h.features().len());
}

#[test]
fn presets_are_different_people_with_realistic_proportions() {
    let (m, f) = (Head::male(), Head::female());
    for h in [&m, &f] {
        let ipd = h.ipd();
        assert!((58.0..=70.0).contains(&ipd), "ipd {ipd}");
        assert!((ipd - h.params().unwrap().ipd).abs() < 0.01);
        // Face width across the cheekbones: the skin's extent at cheek height, in front
        // of the ears.
        let skin = h
            .surfaces()
            .iter()
            .find(|s| s.kind == SurfaceKind::Skin)
            .unwrap()
            .vertices
            .clone();
        let width = skin
            .map(|v| h.positions()[v as usize])
            .filter(|p| (0.0..30.0).contains(&p.y) && p.z < 40.0)
            .map(|p| p.x.abs())
            .fold(0.0f32, f32::max)
            * 2.0;
        assert!((125.0..=155.0).contains(&width), "face width {width}");
    }
    let mean_diff: f32 = m
        .positions()
        .iter()
        .zip(f.positions())
        .map(|(a, b)| (*a - *b).length())
        .sum::<f32>()
        / m.vertex_count() as f32;
    assert!(
        mean_diff > 3.0,
        "presets differ by only {mean_diff} mm on average"
    );
    let la = m.feature_layout();
    let lb = f.feature_layout();
    assert!(
        la.iter()
            .zip(&lb)
            .filter(|(a, b)| (Vec3::from(**a) - Vec3::from(**b)).length() > 1.0)
            .count()
            > 15
    );
}

#[test]
fn random_subjects_are_deterministic_and_varied() {
    let (a, b, c) = (Head::random(7), Head::random(7), Head::random(8));
    assert!(
        a.positions()
            .iter()
            .zip(b.positions())
            .all(|(p, q)| p.to_array().map(f32::to_bits) == q.to_array().map(f32::to_bits))
    );
    assert_ne!(a.params(), c.params());
    assert!(
        a.positions()
            .iter()
            .zip(c.positions())
            .any(|(p, q)| (*p - *q).length() > 2.0)
    );
    for seed in 0..40 {
        let ipd = facecast_face::ShapeParams::random(seed).ipd;
        assert!((58.0..=70.0).contains(&ipd), "seed {seed}: ipd {ipd}");
    }
}

#[test]
fn many_random_subjects_are_sound() {
    for seed in 100..130 {
        let h = Head::random(seed);
        let skin = h.surfaces().iter().find(|s| s.kind == SurfaceKind::Skin).unwrap();
        for t in &h.triangles()[skin.triangles.start as usize..skin.triangles.end as usize] {
            let [a, b, c] = t.map(|i| h.positions()[i as usize]);
            assert!(
                0.5 * (b - a).cross(c - a).length() > 0.01,
                "seed {seed}: degenerate triangle at {a}"
            );
            // No skin in front of an eyeball cuts into it.
            for s in [(a + b + c) / 3.0, (a + b) / 2.0, (b + c) / 2.0, (a + c) / 2.0] {
                for e in h.eyeballs() {
                    assert!(
                        (s - e.center).length() > e.radius,
                        "seed {seed}: skin inside an eyeball at {s}"
                    );
                }
            }
        }
        assert!((58.0..=70.0).contains(&h.ipd()));
        assert!((2500..=3500).contains(&h.vertex_count()));
    }
}

#[test]
fn presets_by_name() {
    assert_eq!(
        Head::preset("male").unwrap().positions(),
        Head::male().positions()
    );
    assert_eq!(
        Head::preset("female").unwrap().positions(),
        Head::female().positions()
    );
    assert_eq!(
        Head::preset("random:9").unwrap().positions(),
        Head::random(9).positions()
    );
    for bad in ["", "Male", "random:", "random:x", "robot"] {
        assert!(Head::preset(bad).is_none(), "{bad}");
    }
}

#[test]
fn skin_coordinates_chart_the_surface() {
    let h = Head::female();
    let skin = h.surfaces().iter().find(|s| s.kind == SurfaceKind::Skin).unwrap();
    let uv = h.skin_uv();
    for t in &h.triangles()[skin.triangles.start as usize..skin.triangles.end as usize] {
        let [a, b, c] = t.map(|i| uv[i as usize]);
        assert!(
            (b - a).perp_dot(c - a).abs() > 1e-3,
            "flat skin-coordinate triangle {t:?}"
        );
    }
    // Millimetre-like scale: across the face from eye corner to eye corner.
    let f = |id: PointId| uv[h.feature_vertex(id) as usize];
    let span = (f(PointId::LeftEyeOuter) - f(PointId::RightEyeOuter)).length();
    assert!((70.0..130.0).contains(&span), "{span}");
}

#[test]
fn bad_shape_parameters_are_reported_and_clamped() {
    use facecast_face::ShapeParams;
    assert!(ShapeParams::default().validate().is_ok());
    assert!(ShapeParams::male().validate().is_ok());
    assert!(ShapeParams::female().validate().is_ok());
    for seed in 0..20 {
        assert!(ShapeParams::random(seed).validate().is_ok(), "seed {seed}");
    }
    let bad = ShapeParams {
        ipd: f32::NAN,
        nose_width: -3.0,
        ..ShapeParams::default()
    };
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("ipd") && e.contains("NaN"), "{e}");
    let e = ShapeParams {
        pupil_radius: 3.9,
        iris_radius: 4.6,
        ..ShapeParams::default()
    }
    .validate();
    assert!(e.is_ok());
    let e = ShapeParams {
        pupil_radius: 3.9,
        iris_radius: 5.0,
        eye_height: 100.0,
        ..ShapeParams::default()
    }
    .validate();
    assert!(e.unwrap_err().to_string().contains("eye_height"));
    // Wild values still make a sound head.
    let wild = ShapeParams {
        face_width: 1e9,
        face_height: -5.0,
        ipd: f32::INFINITY,
        nose_projection: f32::NAN,
        lip_fullness: 100.0,
        pupil_radius: 9.0,
        ..ShapeParams::default()
    };
    let h = Head::generate(&wild);
    assert_eq!(h.vertex_count(), Head::male().vertex_count());
    assert!(h.positions().iter().all(|p| p.is_finite()));
    assert!(h.params().unwrap().validate().is_ok());
    assert_eq!(h.params().unwrap().ipd, ShapeParams::default().ipd);
}

#[test]
fn extreme_subjects_are_sound() {
    use facecast_face::ShapeParams;
    // Every dimension at the bottom of its range, then at the top.
    let at = |v: f32| {
        ShapeParams {
            face_width: v,
            face_height: v,
            skull_width: v,
            head_depth: v,
            jaw_width: v,
            chin_projection: v,
            ipd: v,
            eye_width: v,
            eye_height: v,
            iris_radius: v,
            pupil_radius: v,
            nose_length: v,
            nose_width: v,
            nose_projection: v,
            brow_height: v,
            brow_thickness: v,
            lip_fullness: v,
            mouth_width: v,
            forehead_height: v,
            ..ShapeParams::default()
        }
        .clamped()
    };
    for p in [at(-1e6), at(1e6)] {
        assert!(p.validate().is_ok(), "{p:?}");
        let h = Head::generate(&p);
        for (k, t) in h.triangles().iter().enumerate() {
            let [a, b, c] = t.map(|i| h.positions()[i as usize]);
            assert!(
                0.5 * (b - a).cross(c - a).length() > 0.01,
                "{p:?}: triangle {k} degenerate at {a}"
            );
        }
        let shut = h.deformed(&facecast_face::Expression {
            blink: [1.0; 2],
            ..Default::default()
        });
        assert_eq!(h.eye_open(&shut), Some([0.0, 0.0]));
        assert_eq!(h.eye_open(h.positions()), Some([1.0, 1.0]));
    }
}
