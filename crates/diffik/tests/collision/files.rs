//! URDF collision elements, STL files and the capsule fit.

use super::*;

// URDF and STL

fn binary_stl(triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut out = vec![0u8; 80];
    out.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
    for t in triangles {
        out.extend_from_slice(&[0u8; 12]);
        for v in t {
            for x in v {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        out.extend_from_slice(&[0u8; 2]);
    }
    out
}

fn tetrahedron(s: f32) -> Vec<[[f32; 3]; 3]> {
    let p = [[0.0, 0.0, 0.0], [s, 0.0, 0.0], [0.0, s, 0.0], [0.0, 0.0, s]];
    vec![[p[0], p[1], p[2]], [p[0], p[1], p[3]], [p[0], p[2], p[3]], [p[1], p[2], p[3]]]
}

fn ascii_stl(triangles: &[[[f32; 3]; 3]]) -> String {
    let mut s = String::from("solid t\n");
    for t in triangles {
        s.push_str("facet normal 0 0 0\n outer loop\n");
        for v in t {
            s.push_str(&format!("  vertex {} {} {}\n", v[0], v[1], v[2]));
        }
        s.push_str(" endloop\nendfacet\n");
    }
    s + "endsolid t\n"
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("diffik-collision-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(d.join("mypkg/meshes")).unwrap();
    d
}

const URDF: &str = r#"<robot name="two">
  <link name="base"><collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <link name="l1">
    <collision name="l1_cyl"><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.05" length="0.3"/></geometry></collision>
    <collision><geometry><sphere radius="0.06"/></geometry></collision>
  </link>
  <link name="l2"><collision><origin xyz="0 0 0.1"/><geometry><capsule radius="0.04" length="0.2"/></geometry></collision></link>
  <link name="l3">
    <collision><geometry><mesh filename="package://mypkg/meshes/tet.stl" scale="2 2 2"/></geometry></collision>
    <collision><geometry><mesh filename="package://mypkg/meshes/tet_ascii.stl"/></geometry></collision>
  </link>
  <link name="finger"><collision><geometry><sphere radius="0.01"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.4"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0 0 0.4"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="jf" type="prismatic"><parent link="l3"/><child link="finger"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
</robot>"#;

#[test]
fn urdf_collision_elements_load_with_meshes_through_package_dirs() {
    let dir = temp_dir("urdf");
    std::fs::write(dir.join("mypkg/meshes/tet.stl"), binary_stl(&tetrahedron(0.05))).unwrap();
    std::fs::write(dir.join("mypkg/meshes/tet_ascii.stl"), ascii_stl(&tetrahedron(0.05))).unwrap();
    let model =
        Model::from_urdf_str(URDF, &diffik::UrdfOptions { tip: Some("l3".into()), ..Default::default() }).unwrap();
    let options = CollisionUrdfOptions { package_dirs: vec![dir.clone()], ..Default::default() };
    let cm = CollisionModel::from_urdf_str(&model, URDF, &options).unwrap();
    let names: Vec<&str> = cm.geometries().iter().map(|g| g.name.as_str()).collect();
    assert_eq!(names, ["base_0", "l1_cyl", "l1_1", "l2_0", "l3_0", "l3_1"]);
    assert_eq!(cm.skipped_links(), ["finger"]);
    match &cm.geometries()[1].shape {
        Shape::Capsule { a, b, radius } => {
            assert_eq!((*radius, a.z, b.z), (0.05, -0.15, 0.15), "a cylinder is its capsule");
        }
        other => panic!("{other:?}"),
    }
    match &cm.geometries()[4].shape {
        Shape::ConvexHull(h) => {
            let top = h.vertices().iter().map(|v| v.z).fold(0.0, f64::max);
            assert!((top - 0.1).abs() < 1e-7, "scale 2 applied: {top}");
        }
        other => panic!("{other:?}"),
    }
    // base (body -1) and l2 (body 1) are not adjacent; base and l1 are.
    assert!(cm.pairs().iter().any(|p| cm.geometries()[p.a].name == "base_0" && p.b == Side::Robot(3)));
    assert!(!cm.pairs().iter().any(|p| cm.geometries()[p.a].name == "base_0" && p.b == Side::Robot(1)));
    // As fitted capsules.
    let capsules =
        CollisionModel::from_urdf_str(&model, URDF, &CollisionUrdfOptions { mesh: MeshMode::Capsule, ..options })
            .unwrap();
    assert!(matches!(capsules.geometries()[4].shape, Shape::Capsule { .. }));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn urdf_errors_say_what_to_fix() {
    let model =
        Model::from_urdf_str(URDF, &diffik::UrdfOptions { tip: Some("l3".into()), ..Default::default() }).unwrap();
    let err = CollisionModel::from_urdf_str(&model, URDF, &CollisionUrdfOptions::default()).unwrap_err().to_string();
    assert!(err.contains("package_dirs") && err.contains("mypkg"), "{err}");
    let entity = URDF.replace("<robot", "<!DOCTYPE r [<!ENTITY a \"b\">]><robot");
    let err = CollisionModel::from_urdf_str(&model, &entity, &CollisionUrdfOptions::default()).unwrap_err().to_string();
    assert!(err.contains("entity"), "the URDF guard runs first: {err}");
    let dae = URDF.replace("tet.stl", "tet.dae");
    let dir = temp_dir("dae");
    std::fs::write(dir.join("mypkg/meshes/tet.dae"), "x").unwrap();
    let opts = CollisionUrdfOptions { package_dirs: vec![dir.clone()], ..Default::default() };
    let err = CollisionModel::from_urdf_str(&model, &dae, &opts).unwrap_err().to_string();
    assert!(err.contains("STL"), "{err}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn hostile_stl_files_are_errors() {
    let good = binary_stl(&tetrahedron(1.0));
    assert_eq!(collision::read_stl(&good, "t").unwrap().len(), 12);
    // A header claiming 4 billion triangles in a small file.
    let mut lying = good.clone();
    lying[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
    let err = collision::read_stl(&lying, "t").unwrap_err().to_string();
    assert!(err.contains("4294967295 triangles"), "{err}");
    // Truncated, empty, NaN, text garbage, too few vertices.
    assert!(collision::read_stl(&good[..good.len() - 1], "t").is_err());
    assert!(collision::read_stl(b"", "t").is_err());
    let mut nan = good.clone();
    nan[84 + 12..84 + 16].copy_from_slice(&f32::NAN.to_le_bytes());
    assert!(collision::read_stl(&nan, "t").unwrap_err().to_string().contains("non-finite"));
    assert!(collision::read_stl(b"solid x\n vertex 1 2 nope\n", "t").unwrap_err().to_string().contains("not a number"));
    assert!(collision::read_stl(b"solid x\n vertex 1 2 3\n", "t").unwrap_err().to_string().contains("whole number"));
    assert!(collision::read_stl(b"solid x\n vertex 1 2", "t").is_err());
    assert!(collision::read_stl(&[0xff; 200], "t").is_err());
    // Too many points for a hull (on a sphere, where every point is a vertex).
    let many: Vec<Vector3<f64>> = (0..collision::MAX_HULL_POINTS + 1)
        .map(|i| {
            let (a, b) = (i as f64 * 0.618_034, i as f64 * 0.1);
            Vector3::new(a.cos() * b.sin(), a.sin() * b.sin(), b.cos())
        })
        .collect();
    assert!(Shape::convex_hull(&many).unwrap_err().to_string().contains("at most"));
    // A flat mesh has no convex hull.
    let flat = collision::read_stl(&binary_stl(&[[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]]), "t").unwrap();
    assert!(Shape::convex_hull(&flat).unwrap_err().to_string().contains("volume"));
}

#[test]
fn a_fitted_capsule_holds_every_point() {
    let mut rng = Rng::new(SEED ^ 23);
    for _ in 0..cases() {
        let scale = rng.vector3(0.01, 0.3);
        let rot = random_rotation(&mut rng);
        let pts: Vec<Vector3<f64>> = (0..50).map(|_| rot * rng.vector3(-1.0, 1.0).component_mul(&scale)).collect();
        let cap = collision::fit_capsule(&pts).unwrap();
        let probe = Shape::sphere(1e-12).unwrap();
        for p in &pts {
            let d = collision::distance(&probe, &SE3::from_translation(*p), &cap, &SE3::identity()).unwrap();
            assert!(d.distance <= 1e-9, "{d:?}");
        }
    }
}
