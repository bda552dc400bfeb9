//! Every documented random-walk key of `gnss-pv` is read: each component of `random_walk.p`
//! and `random_walk.v` changes the estimates (once only `v[0]`, `b` and `d` were).

use crate::common::command as estimator;

#[test]
fn every_random_walk_component_changes_the_result() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("gnss.csv");
    estimator()
        .args(["simulate", "gnss-pv", "--duration", "20", "-o"])
        .arg(&data)
        .assert()
        .success();
    let run = |set: Option<&str>| {
        let mut c = estimator();
        c.args(["run", "gnss-pv", "-o", "-", "-i"]).arg(&data);
        if let Some(s) = set {
            c.args(["--set", s]);
        }
        let out = c.output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        out.stdout
    };
    let base = run(None);
    for key in ["p[0]", "p[1]", "p[2]", "v[0]", "v[1]", "v[2]", "b", "d"] {
        let changed = run(Some(&format!("random_walk.{key}=0.7")));
        assert_ne!(changed, base, "random_walk.{key} changed nothing");
    }
}
