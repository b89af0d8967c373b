//! The hostile-input corpus in `tests/data/hostile/`: each case of `cases.json` runs the binary
//! and checks its exit code, a piece of its message, and that a failed run leaves no output file.

mod common;

use std::path::Path;

#[test]
fn hostile_corpus_gets_its_exit_codes_and_messages() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hostile");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("cases.json")).unwrap()).unwrap();
    let cases = manifest["cases"].as_array().unwrap();
    let gpu = common::gpu("hostile_corpus_gets_its_exit_codes_and_messages").is_some();
    let mut ran = 0;
    for (i, case) in cases.iter().enumerate() {
        if case["gpu"].as_bool() == Some(true) && !gpu {
            eprintln!("case {i}: skipped: no adapter");
            continue;
        }
        let out = common::tmp(&format!("hostile-{i}"));
        let args: Vec<String> = case["args"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| {
                a.as_str()
                    .unwrap()
                    .replace("{DIR}", dir.to_str().unwrap())
                    .replace("{OUT}", out.to_str().unwrap())
            })
            .collect();
        let run = std::process::Command::new(env!("CARGO_BIN_EXE_casteljau"))
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        let want = case["exit"].as_i64().unwrap() as i32;
        assert_eq!(run.status.code(), Some(want), "case {i} {args:?}: {stderr}");
        let needle = case["stderr"].as_str().unwrap();
        assert!(
            stderr.contains(needle),
            "case {i} {args:?}: stderr should contain {needle:?}: {stderr}"
        );
        assert!(
            stderr.len() < 1000,
            "case {i}: a {}-byte message",
            stderr.len()
        );
        if want != 0 {
            for ext in ["json", "png", "csv"] {
                let file = out.with_extension(ext);
                assert!(
                    !file.exists(),
                    "case {i}: a failed run left {}",
                    file.display()
                );
            }
        }
        ran += 1;
    }
    assert!(ran >= cases.len() - 1, "ran {ran} of {} cases", cases.len());
    // The corpus is read-only input: nothing was written into it.
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{names:?}");
}
