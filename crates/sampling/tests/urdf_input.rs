//! Malformed URDF input (the hardening issue): each case is an error naming the file, never
//! a misleading message or a silently accepted robot.

use cpnav_sampling::footprint_from_urdf_file;
use std::path::PathBuf;

fn write(name: &str, text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

fn error_of(name: &str, text: &str) -> String {
    let (_dir, path) = write(name, text);
    footprint_from_urdf_file(&path, None)
        .unwrap_err()
        .to_string()
}

const BOX: &str = r#"<collision><geometry><box size="0.6 0.4 0.1"/></geometry></collision>"#;

#[test]
fn html_passed_as_urdf_says_not_a_urdf_not_no_root_link() {
    let e = error_of(
        "page.urdf",
        "<!DOCTYPE html>\n<html><head><title>404</title></head><body>Not found</body></html>\n",
    );
    assert!(
        e.contains("page.urdf") && e.contains("<html>") && e.contains("not a URDF"),
        "{e}"
    );
    assert!(!e.contains("root link"), "{e}");
    let e = error_of("empty.urdf", "");
    assert!(e.contains("empty.urdf") && e.contains("not a URDF"), "{e}");
}

#[test]
fn duplicate_urdf_link_names_are_an_error() {
    let text = format!(
        "<?xml version=\"1.0\"?>\n<robot name=\"r\"><link name=\"base\">{BOX}</link>\
         <link name=\"base\">{BOX}</link></robot>\n"
    );
    let e = error_of("dup.urdf", &text);
    assert!(
        e.contains("dup.urdf") && e.contains("\"base\" appears twice"),
        "{e}"
    );
}

#[test]
fn a_robot_without_links_says_so() {
    let e = error_of("nolinks.urdf", "<robot name=\"r\"></robot>\n");
    assert!(e.contains("nolinks.urdf") && e.contains("no <link>"), "{e}");
}

#[test]
fn a_valid_robot_after_comments_and_a_declaration_still_loads() {
    let text = format!(
        "\u{feff}<?xml version=\"1.0\"?>\n<!-- a comment -->\n<robot name=\"r\"><link name=\"base\">{BOX}</link></robot>\n"
    );
    let (_dir, path) = write("ok.urdf", &text);
    let fp = footprint_from_urdf_file(&path, None).unwrap();
    assert_eq!(fp.vertices().unwrap().len(), 4);
}

#[test]
fn a_flat_urdf_footprint_is_an_error_not_a_parry_panic() {
    for geometry in [
        r#"<box size="0 0 1"/>"#,
        r#"<box size="1 0 1"/>"#,
        r#"<cylinder radius="0" length="1"/>"#,
    ] {
        let text = format!(
            "<robot name=\"r\"><link name=\"base\"><collision><geometry>{geometry}</geometry></collision></link></robot>\n"
        );
        let e = error_of("flat.urdf", &text);
        assert!(
            e.contains("flat.urdf") && e.contains("no area"),
            "{geometry}: {e}"
        );
    }
}

#[test]
fn a_deeply_nested_urdf_is_an_error_not_a_stack_overflow() {
    // 8000 nested elements (8004 with robot, link, collision, geometry) overflowed the XML
    // parser's stack: the process aborted
    let deep = format!(
        "<robot name=\"r\"><link name=\"base\">{}{BOX}{}</link></robot>",
        "<a>".repeat(8000),
        "</a>".repeat(8000)
    );
    let e = error_of("deep.urdf", &deep);
    assert!(
        e.contains("deep.urdf") && e.contains("nested 8004 deep: at most 64"),
        "{e}"
    );
    // comments, CDATA, quoted `>` and self-closing tags do not nest (100 of each would pass
    // the cap if they did); a shallow file still loads
    let many = "<a>".repeat(100);
    let closed = "<inertial/>".repeat(100);
    let shallow = format!(
        "<?xml version=\"1.0\"?><!-- {many} --><robot name=\"r\"><link name=\"base>\">\
         <![CDATA[{many}]]>{BOX}</link>{closed}</robot>"
    );
    let (_dir, path) = write("ok.urdf", &shallow);
    footprint_from_urdf_file(&path, None).expect("a shallow URDF loads");
}
