//! OBJ round trip, landmark files, and malformed input.

use facecast_face::obj::ObjMesh;
use facecast_face::{Expression, FaceError, Head, Region};
use facecast_protocol::points::PointId;

fn written(head: &Head) -> String {
    let mut buf = Vec::new();
    head.write_obj(head.positions(), &mut buf).unwrap();
    String::from_utf8(buf).unwrap()
}

#[test]
fn obj_round_trip_keeps_the_mesh() {
    let head = Head::female();
    let back = Head::from_obj(&written(&head), &head.landmarks_json()).unwrap();
    assert_eq!(back.vertex_count(), head.vertex_count());
    assert_eq!(back.triangles(), head.triangles());
    assert_eq!(back.triangle_materials(), head.triangle_materials());
    assert_eq!(back.features(), head.features());
    for (a, b) in back.positions().iter().zip(head.positions()) {
        assert!((*a - *b).length() < 1e-4, "{a} vs {b}");
    }
    for (a, b) in back.skin_uv().iter().zip(head.skin_uv()) {
        assert_eq!(a, b);
    }
    assert!((back.ipd() - head.ipd()).abs() < 1e-3);
}

#[test]
fn loaded_head_has_inferred_regions_and_a_blend_rig() {
    let head = Head::male();
    let back = Head::from_obj(&written(&head), &head.landmarks_json()).unwrap();
    for k in 0..8u8 {
        let v = back.features()[14 + k as usize] as usize;
        assert_eq!(back.regions()[v], Region::Lip(k), "lip point {}", 14 + k);
    }
    for (i, side) in [
        (7usize, facecast_face::Side::Right),
        (8, facecast_face::Side::Left),
    ] {
        assert!(matches!(back.regions()[back.features()[i] as usize], Region::Eye(s, 5) if s == side));
    }
    assert_eq!(
        back.regions()[back.feature_vertex(PointId::LeftNostril) as usize],
        Region::Nose
    );
    let v = back.feature_vertex(PointId::LowerLipCenter) as usize;
    let p = back.deformed(&Expression {
        jaw_open: 1.0,
        ..Expression::NEUTRAL
    });
    assert!(p[v].y - back.positions()[v].y > 5.0);
    // No lids or eyeballs: no eye-open measure, blink does nothing.
    assert_eq!(back.eye_open(back.positions()), None);
    let b = back.deformed(&Expression {
        blink: [1.0, 1.0],
        ..Expression::NEUTRAL
    });
    assert_eq!(b, back.positions());
}

#[test]
fn parses_polygons_negative_indices_and_corner_forms() {
    let obj = "# quad and triangle\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0 1.0 0.5 0.5\nvt 0 0\nvt 1 0\nvn 0 0 1\n\
               usemtl Lip\nf 1/1/1 2/2/1 3//1 4\ng rest\nusemtl unknown_thing\nf -4 -2 -1\n";
    let m = ObjMesh::parse(obj).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 2, 3]]);
    assert_eq!(
        m.materials,
        vec![
            facecast_face::Material::Lip,
            facecast_face::Material::Lip,
            facecast_face::Material::Skin
        ]
    );
    assert_eq!(m.uv[1], glam::Vec2::new(1.0, 0.0));
}

fn obj_line(text: &str) -> usize {
    match ObjMesh::parse(text) {
        Err(FaceError::Obj { line, .. }) => line,
        other => panic!("expected an OBJ error, got {other:?}"),
    }
}

#[test]
fn malformed_obj_reports_the_line() {
    assert_eq!(obj_line("v 0 0 0\nv 1 x 0\n"), 2);
    assert_eq!(obj_line("v 0 0\n"), 1);
    assert_eq!(obj_line("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 4\n"), 5);
    assert_eq!(obj_line("v 0 0 0\nv 1 0 0\nf 1 2\n"), 3);
    assert_eq!(obj_line("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"), 4);
    assert_eq!(obj_line("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/5 2 3\n"), 4);
    assert_eq!(obj_line("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 1 2\n"), 4);
    assert_eq!(obj_line("v 0 0 0\nbogus 1 2\n"), 2);
    assert_eq!(obj_line("v nan 0 0\n"), 1);
    assert_eq!(obj_line("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n"), 4);
    let e = ObjMesh::parse("v 1 0 0\nf 1 2 3\n").unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("out of range"), "{e}");
}

#[test]
fn bad_landmarks_are_clear_errors() {
    let head = Head::male();
    let obj = written(&head);
    let good = head.landmarks_json();
    let check = |text: &str, needle: &str| match Head::from_obj(&obj, text) {
        Err(FaceError::Landmarks(m)) => assert!(m.contains(needle), "`{m}` lacks `{needle}`"),
        other => panic!(
            "expected a landmark error, got {:?}",
            other.map(|h| h.vertex_count())
        ),
    };
    check(&good.replace("\"right_pupil\"", "\"right_pupl\""), "right_pupl");
    check(
        &good.replacen("\"left_nostril\": ", "\"x\": 0, \"zz_unused\": ", 1),
        "unknown feature",
    );
    check("{\"points\": {}}", "missing feature points");
    check(
        &good.replace("\"mm_per_unit\": 1.0", "\"mm_per_unit\": -2.0"),
        "mm_per_unit",
    );
    check(
        &good.replacen(
            &format!("\"upper_lip_center\": {}", head.features()[16]),
            "\"upper_lip_center\": 999999",
            1,
        ),
        "999999",
    );
    check("{ not json", "line 1");
    let huge = good.replace("\"mm_per_unit\": 1.0", "\"mm_per_unit\": 1e38");
    assert!(matches!(Head::from_obj(&obj, &huge), Err(FaceError::Mesh(m)) if m.contains("overflow")));
    assert!(matches!(
        Head::from_obj("v 0 0 0\n", &good),
        Err(FaceError::Mesh(_))
    ));
}

#[test]
fn garbage_never_panics() {
    // Deterministic pseudo-random text built from OBJ-ish tokens.
    let toks = [
        "v",
        "vt",
        "vn",
        "f",
        "1",
        "-1",
        "0",
        "2/3",
        "//",
        "1e40",
        "nan",
        "\n",
        " ",
        "usemtl",
        "#",
        "3.5",
        "/",
        "9999999999999",
    ];
    let mut s = 0x1234_5678_u64;
    for _ in 0..300 {
        let mut text = String::new();
        for _ in 0..60 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            text.push_str(toks[(s >> 33) as usize % toks.len()]);
            text.push(' ');
        }
        let _ = ObjMesh::parse(&text);
        let _ = Head::from_obj(&text, &text);
    }
}

#[test]
fn files_load_with_io_errors_named() {
    let dir = std::env::temp_dir().join(format!("facecast-face-obj-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let head = Head::random(5);
    std::fs::write(dir.join("h.obj"), written(&head)).unwrap();
    std::fs::write(dir.join("h.json"), head.landmarks_json()).unwrap();
    let back = Head::load_obj(dir.join("h.obj"), dir.join("h.json")).unwrap();
    assert_eq!(back.vertex_count(), head.vertex_count());
    let e = Head::load_obj(dir.join("missing.obj"), dir.join("h.json")).unwrap_err();
    assert!(matches!(e, FaceError::Io { .. }) && e.to_string().contains("missing.obj"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn inconsistent_parsed_meshes_are_rejected() {
    let head = Head::male();
    let marks = facecast_face::obj::Landmarks::parse(&head.landmarks_json()).unwrap();
    let mut mesh = ObjMesh::parse(&written(&head)).unwrap();
    mesh.triangles.push([0, 1, 1_000_000]);
    mesh.materials.push(facecast_face::Material::Skin);
    assert!(
        matches!(Head::from_obj_mesh(mesh.clone(), &marks), Err(FaceError::Mesh(m)) if m.contains("indexes past"))
    );
    mesh.materials.pop();
    assert!(matches!(Head::from_obj_mesh(mesh, &marks), Err(FaceError::Mesh(m)) if m.contains("lengths")));
    let mut bad = marks.clone();
    bad.points.remove("left_pupil");
    let mesh = ObjMesh::parse(&written(&head)).unwrap();
    assert!(
        matches!(Head::from_obj_mesh(mesh, &bad), Err(FaceError::Landmarks(m)) if m.contains("left_pupil"))
    );
}
