//! The corpus of malformed inputs under `tests/data/bad/<kind>/`: every file must give a clear
//! error naming the file, exit status 2, and no panic. Each kind is read by the command that
//! reads that format.

use std::path::Path;

use assert_cmd::Command;

/// The command line that reads a file of each kind (the file is appended).
fn command_for(kind: &str, out: &Path) -> Option<Vec<String>> {
    let out = out.to_string_lossy().to_string();
    let v = |a: &[&str]| Some(a.iter().map(|s| s.to_string()).collect());
    match kind {
        "skeleton" => v(&["skeleton", "check"]),
        "keypoints" => v(&["solve", "--skeleton", "human", "-o", &out]),
        "bvh" => v(&["synth", "-o", &out]),
        "session" => v(&["solve", "-o", &out]),
        "import" => v(&["import", "--skeleton", "human", "-o", &out]),
        "gltf" => v(&["skeleton", "check"]),
        _ => None,
    }
}

#[test]
fn every_malformed_input_is_refused_cleanly() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let mut count = 0;
    let mut kinds: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    kinds.sort();
    for kind_dir in kinds {
        let kind = kind_dir.file_name().unwrap().to_string_lossy().to_string();
        let Some(args) = command_for(&kind, &out) else {
            panic!("tests/data/bad/{kind}: no command reads this kind; add it to command_for");
        };
        let mut files: Vec<_> = std::fs::read_dir(&kind_dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        for file in files {
            let output = Command::cargo_bin("celcap")
                .unwrap()
                .args(&args)
                .arg(&file)
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&output.stderr);
            let name = file.file_name().unwrap().to_string_lossy();
            assert_eq!(
                output.status.code(),
                Some(2),
                "{kind}/{name}: exit {:?}, stderr: {stderr}",
                output.status.code()
            );
            assert!(
                stderr.contains(name.as_ref()),
                "{kind}/{name}: the message must name the file: {stderr}"
            );
            assert!(
                !stderr.contains("panicked"),
                "{kind}/{name}: panicked: {stderr}"
            );
            assert!(!out.exists(), "{kind}/{name}: an output was written");
            count += 1;
        }
    }
    assert!(
        count >= 30,
        "the corpus has {count} files; keep at least 30"
    );
}
