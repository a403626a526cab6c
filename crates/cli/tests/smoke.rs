//! Smoke test of the binary: it starts, prints its version and help, and rejects an unknown
//! command. The end-to-end tests of each command family are the other files of this folder.

#[test]
fn version_and_help_run() {
    let bin = env!("CARGO_BIN_EXE_cpnav");
    for arg in ["--version", "--help"] {
        let out = std::process::Command::new(bin)
            .arg(arg)
            .output()
            .expect("runs");
        assert!(out.status.success(), "{arg}");
        assert!(String::from_utf8_lossy(&out.stdout).contains("cpnav"));
    }
    let out = std::process::Command::new(bin)
        .arg("no-such-command")
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
}
