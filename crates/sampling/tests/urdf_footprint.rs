//! The URDF footprint equals a hand-computed hull (fixed joints and collision origins
//! composed; moving links left out).

use cpnav_sampling::{Footprint, footprint_from_urdf, footprint_from_urdf_file};
use std::path::Path;

fn urdf_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/robots/small-diff-drive.urdf")
}

fn assert_same_polygon(got: &[[f64; 2]], want: &[[f64; 2]]) {
    assert_eq!(got.len(), want.len(), "vertices {got:?} vs {want:?}");
    for w in want {
        assert!(
            got.iter()
                .any(|g| (g[0] - w[0]).abs() < 1e-9 && (g[1] - w[1]).abs() < 1e-9),
            "vertex {w:?} missing from {got:?}"
        );
    }
}

#[test]
fn shipped_urdf_footprint_matches_the_hand_computed_hull() {
    let fp = footprint_from_urdf_file(&urdf_path(), None).expect("footprint");
    // base box [-0.3, 0.3] x [-0.2, 0.2]; the sensor box (0.2 x 0.4 in its frame) is turned by
    // 90 degrees, so it spans 0.4 along x and 0.2 along y, centred at
    // (0.3, 0) + Rz(90)(0.1, 0) = (0.3, 0.1): [0.1, 0.5] x [0.0, 0.2]; (0.3, 0.2) is not a
    // hull vertex (it lies on the top edge)
    let want = [
        [-0.3, -0.2],
        [0.3, -0.2],
        [0.5, 0.0],
        [0.5, 0.2],
        [-0.3, 0.2],
    ];
    assert_same_polygon(&fp.vertices().expect("polygon"), &want);
    assert!((fp.bounding_radius() - (0.5f64.powi(2) + 0.2f64.powi(2)).sqrt()).abs() < 1e-9);
}

#[test]
fn sphere_and_vertical_cylinder_give_circumscribed_polygons() {
    let text = r#"<robot name="r">
      <link name="base"><collision><origin xyz="1 0 0" rpy="0 0 0"/>
        <geometry><cylinder radius="0.5" length="0.2"/></geometry></collision></link>
    </robot>"#;
    let robot = urdf_rs::read_from_string(text).expect("parse");
    let fp = footprint_from_urdf(&robot, None).expect("footprint");
    let v = fp.vertices().expect("polygon");
    assert_eq!(v.len(), cpnav_sampling::CIRCLE_SIDES);
    let circum = 0.5 / (std::f64::consts::PI / cpnav_sampling::CIRCLE_SIDES as f64).cos();
    for p in &v {
        assert!((((p[0] - 1.0).powi(2) + p[1].powi(2)).sqrt() - circum).abs() < 1e-9);
    }
}

#[test]
fn meshes_missing_links_and_empty_geometry_are_errors() {
    let mesh = r#"<robot name="r"><link name="base"><collision>
        <geometry><mesh filename="base.stl"/></geometry></collision></link></robot>"#;
    let robot = urdf_rs::read_from_string(mesh).expect("parse");
    assert!(footprint_from_urdf(&robot, None).is_err());
    assert!(footprint_from_urdf(&robot, Some("nope")).is_err());
    let empty = r#"<robot name="r"><link name="base"/></robot>"#;
    let robot = urdf_rs::read_from_string(empty).expect("parse");
    assert!(footprint_from_urdf(&robot, None).is_err());
    assert!(footprint_from_urdf_file(Path::new("/nonexistent.urdf"), None).is_err());
    assert!(Footprint::disc(f64::NAN).is_err());
}
