//! The `casteljau` command line: output formats, exit codes and every bad input.

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::{casteljau, tmp};

fn write(name: &str, text: &str) -> PathBuf {
    let p = tmp(name);
    std::fs::write(&p, text).unwrap();
    p
}

const SEGMENTS: &str = r#"{"segments": [
  {"points": [[0, 0], [2, 4]]},
  {"points": [[0, 0, 0], [1, 2, 3], [2, 0, 1]], "interval": [1, 3]},
  {"points": [[1, 0], [1, 1], [0, 1]], "weights": [1, 0.7071067811865476, 1]},
  {"points": [[0, 0], [1, 2], [3, 2], [4, 0]], "gamma": [1.5, 2.5]}
]}"#;

/// Run the binary and require success, showing its stderr otherwise.
fn succeeds(args: &[&str]) -> Output {
    let run = casteljau(args);
    assert!(
        run.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    run
}

fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("valid JSON on stdout")
}

#[test]
fn eval_samples_on_the_cpu_backend() {
    let f = write("eval.json", SEGMENTS);
    let v = json(&casteljau(&[
        "eval",
        f.to_str().unwrap(),
        "--samples",
        "5",
        "--backend",
        "cpu",
    ]));
    let segs = v["segments"].as_array().unwrap();
    assert_eq!(segs.len(), 4);
    // Segment 0 is the line (0,0)–(2,4): t = 0, .25, …, 1 gives (2t, 4t).
    let t: Vec<f64> = segs[0]["t"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(t, vec![0.0, 0.25, 0.5, 0.75, 1.0]);
    let p = &segs[0]["points"][1];
    assert_eq!((p[0].as_f64().unwrap(), p[1].as_f64().unwrap()), (0.5, 1.0));
    // Segment 1 is 3D over [1, 3]: three coordinates, t spans the interval.
    assert_eq!(segs[1]["points"][0].as_array().unwrap().len(), 3);
    assert_eq!(segs[1]["t"][4].as_f64().unwrap(), 3.0);
    // Segment 2 is the exact quarter circle.
    for p in segs[2]["points"].as_array().unwrap() {
        let (x, y) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
        assert!((x.hypot(y) - 1.0).abs() < 1e-12);
    }
    // Segment 3 is a γ-cubic: its end tangent is γ₁(p₁ − p₀) — the second control point is
    // p₀ + γ₁/3 (p₁ − p₀) = (0.5, 1), so the midpoint of the Bézier form is checked.
    let mid = &segs[3]["points"][2];
    let want = (
        0.125 * 0.0 + 0.375 * 0.5 + 0.375 * (4.0 - 2.5 / 3.0) + 0.125 * 4.0,
        0.375 * 1.0 + 0.375 * (2.0 * 2.5 / 3.0),
    );
    assert!(
        (mid[0].as_f64().unwrap() - want.0).abs() < 1e-12
            && (mid[1].as_f64().unwrap() - want.1).abs() < 1e-12,
        "{mid} vs {want:?}"
    );
}

#[test]
fn eval_explicit_t_and_gpu_agrees_with_cpu() {
    let f = write(
        "eval_t.json",
        r#"{"segments": [{"points": [[0, 0], [1, 2], [3, 1]]}, {"points": [[1, 1], [2, 2]], "weights": [1, 3]}]}"#,
    );
    let cpu = json(&casteljau(&[
        "eval",
        f.to_str().unwrap(),
        "--t",
        "0,0.3,1",
        "--backend",
        "cpu",
    ]));
    assert_eq!(cpu["segments"][0]["t"].as_array().unwrap().len(), 3);
    if common::gpu("eval_explicit_t_and_gpu_agrees_with_cpu").is_none() {
        return;
    }
    for method in ["decasteljau", "horner"] {
        let gpu = json(&casteljau(&[
            "eval",
            f.to_str().unwrap(),
            "--t",
            "0,0.3,1",
            "--method",
            method,
        ]));
        for s in 0..2 {
            for k in 0..3 {
                for c in 0..2 {
                    let a = gpu["segments"][s]["points"][k][c].as_f64().unwrap();
                    let b = cpu["segments"][s]["points"][k][c].as_f64().unwrap();
                    assert!(
                        (a - b).abs() < 1e-5,
                        "{method}: segment {s} vertex {k}: {a} vs {b}"
                    );
                }
            }
        }
    }
}

#[test]
fn tessellate_writes_every_format() {
    let f = write("tess.json", SEGMENTS);
    let f = f.to_str().unwrap();
    let csv = tmp("out.csv");
    let out = casteljau(&[
        "tessellate",
        f,
        "--samples",
        "4",
        "--backend",
        "cpu",
        "--attributes",
        "t,tangent,normal,curvature",
        "-o",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "segment,vertex,t,x,y,z,tx,ty,tz,nx,ny,nz,curvature"
    );
    assert_eq!(lines.count(), 16);

    let bin = tmp("out.bin");
    let out = casteljau(&[
        "tessellate",
        f,
        "--samples",
        "4",
        "--backend",
        "cpu",
        "--attributes",
        "curvature",
        "-o",
        bin.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let b = std::fs::read(&bin).unwrap();
    assert_eq!(&b[..4], b"CSTL");
    let u = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().unwrap());
    assert_eq!(
        (u(4), u(8), u(12)),
        (1, 4, 4),
        "version, segments, attribute bits (curvature)"
    );
    let dims: Vec<u32> = (0..4).map(|s| u(20 + 8 * s)).collect();
    assert_eq!(dims, vec![2, 3, 2, 2]);
    // Per vertex: t, position (dim floats), curvature.
    let floats: usize = dims.iter().map(|d| 4 * (1 + *d as usize + 1)).sum();
    assert_eq!(b.len(), 16 + 8 * 4 + 4 * floats);
    let f32_at = |i: usize| f32::from_le_bytes(b[i..i + 4].try_into().unwrap());
    let first = 16 + 32;
    assert_eq!(
        (f32_at(first), f32_at(first + 4), f32_at(first + 8)),
        (0.0, 0.0, 0.0)
    );
    assert_eq!(
        f32_at(first + 16 + 4),
        2.0 / 3.0,
        "second vertex x of the line"
    );

    let svg = tmp("out.svg");
    let out = casteljau(&[
        "tessellate",
        f,
        "--samples",
        "8",
        "--backend",
        "cpu",
        "-o",
        svg.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let s = std::fs::read_to_string(&svg).unwrap();
    assert!(
        s.starts_with("<svg") && s.matches("<polyline").count() == 4,
        "{s}"
    );

    let v = json(&casteljau(&[
        "tessellate",
        f,
        "--samples",
        "3",
        "--backend",
        "cpu",
        "--attributes",
        "tangent",
    ]));
    assert!(v["segments"][0]["tangent"].is_array() && v["segments"][0].get("normal").is_none());
}

fn fails(args: &[&str], needle: &str) {
    let out = casteljau(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?} should exit 2: {err}");
    assert!(
        err.contains(needle),
        "{args:?}: stderr should mention {needle:?}: {err}"
    );
    assert!(out.stdout.is_empty(), "nothing on stdout on error");
}

#[test]
fn bad_inputs_name_the_problem_and_write_nothing() {
    // demo writes into a folder: an existing file there is refused, and left as it was.
    let file = write("demo-is-a-file", "kept");
    fails(
        &["demo", "-o", file.to_str().unwrap()],
        "is a file: demo writes",
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "kept");
    // The flag is named as the user wrote it (the library calls it the cap).
    fails(
        &[
            "tessellate",
            write("cap-in.json", SEGMENTS).to_str().unwrap(),
            "--tolerance",
            "0.1",
            "--max-vertices",
            "1",
        ],
        "invalid max-vertices: need at least 2",
    );
    // Stroke options without --stroke-width are refused (they were ignored).
    fails(
        &[
            "tessellate",
            write("dash-in.json", SEGMENTS).to_str().unwrap(),
            "--samples",
            "3",
            "--dash",
            "1,1",
        ],
        "invalid dash: applies to strokes",
    );
    // An SVG and --text at once: which to draw is not guessed (the text was ignored).
    let svg = write(
        "text-and-svg.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="4" height="4"/>"#,
    );
    let png = tmp("text-and-svg.png");
    fails(
        &[
            "raster",
            svg.to_str().unwrap(),
            "--text",
            "hi",
            "-o",
            png.to_str().unwrap(),
        ],
        "cannot be used with",
    );
    assert!(!png.exists());
    // --size is the font size of --text: with an SVG it is refused (it was ignored).
    fails(
        &[
            "raster",
            svg.to_str().unwrap(),
            "--size",
            "10",
            "-o",
            png.to_str().unwrap(),
        ],
        "invalid size: is the font size of --text",
    );
    assert!(!png.exists());
    let bad_json = write(
        "bad.json",
        "{\"segments\": [\n  {\"points\": [[0, 0], [1, 1]],}\n]}",
    );
    fails(
        &[
            "eval",
            bad_json.to_str().unwrap(),
            "--samples",
            "3",
            "--backend",
            "cpu",
        ],
        "bad.json:2:",
    );
    let one_point = write(
        "one.json",
        r#"{"segments": [{"points": [[0, 0], [1, 1]]}, {"points": [[0, 0]]}]}"#,
    );
    fails(
        &[
            "eval",
            one_point.to_str().unwrap(),
            "--samples",
            "3",
            "--backend",
            "cpu",
        ],
        "segment 1: a Bézier curve needs at least 2 control points",
    );
    let mixed = write(
        "mixed.json",
        r#"{"segments": [{"points": [[0, 0], [1, 1, 1]]}]}"#,
    );
    fails(
        &[
            "eval",
            mixed.to_str().unwrap(),
            "--samples",
            "3",
            "--backend",
            "cpu",
        ],
        "segment 0: control point 1 has 3 coordinates",
    );
    let root = write(
        "root.json",
        r#"{"segments": [{"points": [[0, 0], [1, 1]], "weights": [1, -1]}]}"#,
    );
    fails(
        &[
            "eval",
            root.to_str().unwrap(),
            "--samples",
            "3",
            "--backend",
            "cpu",
        ],
        "vanishes at t ≈ 0.5",
    );
    let gamma = write(
        "gamma.json",
        r#"{"segments": [{"points": [[0, 0], [1, 1], [2, 0]], "gamma": [1, 1]}]}"#,
    );
    fails(
        &[
            "eval",
            gamma.to_str().unwrap(),
            "--samples",
            "3",
            "--backend",
            "cpu",
        ],
        "cubics",
    );
    let unknown = write(
        "unknown.json",
        r#"{"segments": [{"points": [[0, 0], [1, 1]], "weight": [1, 1]}]}"#,
    );
    fails(
        &[
            "eval",
            unknown.to_str().unwrap(),
            "--samples",
            "3",
            "--backend",
            "cpu",
        ],
        "unknown field",
    );
    let high = format!(
        r#"{{"segments": [{{"points": [{}]}}]}}"#,
        vec!["[0, 0]"; 33].join(",")
    );
    let high = write("high.json", &high);
    fails(
        &[
            "eval",
            high.to_str().unwrap(),
            "--samples",
            "3",
            "--backend",
            "cpu",
        ],
        "degree 32 exceeds",
    );

    let good = write("good.json", SEGMENTS);
    let g = good.to_str().unwrap();
    fails(
        &["eval", g, "--samples", "1", "--backend", "cpu"],
        "at least 2 samples",
    );
    fails(
        &["eval", g, "--t", "0.5,2", "--backend", "cpu"],
        "segment 0: invalid t: t = 2 lies outside",
    );
    fails(
        &[
            "eval",
            g,
            "--t",
            "0.5",
            "--method",
            "forward",
            "--backend",
            "cpu",
        ],
        "uniform steps",
    );
    fails(
        &[
            "tessellate",
            g,
            "--samples",
            "3",
            "--method",
            "forward",
            "--attributes",
            "normal",
            "--backend",
            "cpu",
        ],
        "positions and t only",
    );
    fails(
        &[
            "tessellate",
            g,
            "--samples",
            "3",
            "--attributes",
            "speed",
            "--backend",
            "cpu",
        ],
        "unknown attribute",
    );
    fails(
        &["eval", "/nonexistent/segments.json", "--samples", "3"],
        "/nonexistent/segments.json",
    );

    // An existing output survives a failed run, and no temporary file is left behind.
    let out = tmp("kept.json");
    std::fs::write(&out, "previous").unwrap();
    fails(
        &[
            "tessellate",
            one_point.to_str().unwrap(),
            "--samples",
            "3",
            "--backend",
            "cpu",
            "-o",
            out.to_str().unwrap(),
        ],
        "segment 1",
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "previous");
    fails(
        &[
            "tessellate",
            g,
            "--samples",
            "3",
            "--backend",
            "cpu",
            "-o",
            tmp("x.png").to_str().unwrap(),
        ],
        "unknown extension .png",
    );
    assert!(!tmp("x.png").exists());
    // Temporary files of this test's outputs (`.NAME.*.tmp`); other tests write theirs into the
    // same folder at the same time.
    let leftovers: Vec<_> = std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.ends_with(".tmp")
                && (name.starts_with(".kept.json.") || name.starts_with(".x.png."))
        })
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

fn check_png(path: &Path) {
    let img = image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgba8();
    assert_eq!(img.dimensions(), (1200, 900));
    let dark = img
        .pixels()
        .filter(|p| p[0] < 128 || p[1] < 128 || p[2] < 128)
        .count();
    // Curves 3.5 px wide: far more than 1-pixel strips would cover; and anti-aliased edges.
    assert!(
        dark > 10_000,
        "{}: only {dark} drawn pixels",
        path.display()
    );
    let partial = img
        .pixels()
        .filter(|p| p[0] > 40 && p[0] < 215 && p[1] > 40 && p[1] < 215)
        .count();
    assert!(
        partial > 2000,
        "{}: only {partial} partly covered pixels",
        path.display()
    );
}

#[test]
fn demo_writes_png_and_svg() {
    let dir = tmp("demo-cpu");
    let out = casteljau(&["demo", "-o", dir.to_str().unwrap(), "--backend", "cpu"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    check_png(&dir.join("demo.png"));
    assert!(std::fs::read_to_string(dir.join("demo.svg"))
        .unwrap()
        .contains("<polyline"));
    assert!(String::from_utf8_lossy(&out.stdout).contains("wrote"));
    if common::gpu("demo_writes_png_and_svg").is_none() {
        return;
    }
    // A GPU run on a machine with no display prints nothing on stderr that the program did not
    // write (Mesa's device-select layer used to make libwayland print XDG_RUNTIME_DIR errors).
    let dir = tmp("demo-gpu");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_casteljau"))
        .args(["demo", "-o", dir.to_str().unwrap()])
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("DISPLAY")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.trim().is_empty(),
        "a successful GPU demo wrote to stderr:\n{stderr}"
    );
    check_png(&dir.join("demo.png"));
    // The GPU strokes and the f64 strokes give the same picture.
    let open = |d: &str| image::open(tmp(d).join("demo.png")).unwrap().to_rgba8();
    let d = casteljau::raster::mean_gray_difference(&open("demo-gpu"), &open("demo-cpu")).unwrap();
    assert!(d < 0.3, "GPU and CPU demo.png differ by {d}/255 on average");
}

#[test]
fn tessellate_to_a_tolerance() {
    let f = write("tol.json", SEGMENTS);
    let f = f.to_str().unwrap();
    let v = json(&casteljau(&[
        "tessellate",
        f,
        "--tolerance",
        "0.001",
        "--backend",
        "cpu",
    ]));
    let segs = v["segments"].as_array().unwrap();
    assert_eq!(segs.len(), 4);
    // The line needs one chord; the quarter circle stays within 0.001 of radius 1.
    assert_eq!(segs[0]["points"].as_array().unwrap().len(), 2);
    let pts = segs[2]["points"].as_array().unwrap();
    assert!(pts.len() > 10);
    for w in pts.windows(2) {
        let (a, b) = (
            (w[0][0].as_f64().unwrap(), w[0][1].as_f64().unwrap()),
            (w[1][0].as_f64().unwrap(), w[1][1].as_f64().unwrap()),
        );
        let mid = ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
        assert!(
            1.0 - mid.0.hypot(mid.1) <= 0.001,
            "chord midpoint {mid:?} too far inside the circle"
        );
    }
    fails(
        &["tessellate", f, "--tolerance", "0", "--backend", "cpu"],
        "tolerance",
    );
    fails(
        &["tessellate", f, "--tolerance", "-1", "--backend", "cpu"],
        "tolerance",
    );
    fails(
        &[
            "tessellate",
            f,
            "--tolerance",
            "0.25",
            "--samples",
            "4",
            "--backend",
            "cpu",
        ],
        "cannot be used with",
    );
    fails(
        &[
            "tessellate",
            f,
            "--tolerance",
            "1e-6",
            "--max-vertices",
            "8",
            "--backend",
            "cpu",
        ],
        "segment 1",
    );
    let out = casteljau(&[
        "tessellate",
        f,
        "--tolerance",
        "1e-6",
        "--max-vertices",
        "8",
        "--allow-capped",
        "--backend",
        "cpu",
    ]);
    assert!(
        out.status.success() && String::from_utf8_lossy(&out.stderr).contains("warning: segment 1")
    );
    fails(
        &[
            "tessellate",
            f,
            "--tolerance",
            "0.25",
            "--method",
            "horner",
            "--backend",
            "cpu",
        ],
        "de Casteljau",
    );
    if common::gpu("tessellate_to_a_tolerance").is_some() {
        let gpu = json(&casteljau(&["tessellate", f, "--tolerance", "0.001"]));
        assert_eq!(gpu["segments"].as_array().unwrap().len(), 4);
    }
}

/// The unfinished temporary files (`.NAME.PID.RANDOM.tmp`) in `dir`.
fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') && n.ends_with(".tmp"))
        .collect()
}

#[test]
fn an_interrupted_output_leaves_no_temporary_file_and_the_target_as_it_was() {
    let input = write(
        "interrupt-in.json",
        r#"{"segments": [{"points": [[0, 0], [1, 1], [2, 0]]}]}"#,
    );
    let out = write("interrupt-out.json", "kept");
    let dir = out.parent().unwrap().to_path_buf();
    // About 100 GB of JSON: still being written when the signal comes.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_casteljau"))
        .args([
            "tessellate",
            input.to_str().unwrap(),
            "--samples",
            "4000000000",
        ])
        .args(["--backend", "cpu", "-o", out.to_str().unwrap()])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    while temporaries(&dir).is_empty() {
        assert!(
            started.elapsed().as_secs() < 60 && child.try_wait().unwrap().is_none(),
            "no temporary file appeared"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let kill = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let signalled = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if signalled.elapsed().as_secs() > 30 {
            let _ = child.kill();
            panic!("still running 30 s after SIGTERM");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(
        err.contains("interrupted: 1 unfinished output file(s) removed"),
        "{err}"
    );
    assert_eq!(temporaries(&dir), Vec::<String>::new());
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "kept");
}

#[test]
fn outputs_are_safe_and_checked_before_any_work() {
    let input = write("safe-in.json", SEGMENTS);
    let before = std::fs::read(&input).unwrap();
    let i = input.to_str().unwrap();
    // The input as output (directly or through a symlink) is refused and stays intact.
    fails(
        &[
            "tessellate",
            i,
            "--samples",
            "5",
            "--backend",
            "cpu",
            "-o",
            i,
        ],
        "is the input file",
    );
    let alias = tmp("safe-alias.json");
    let _ = std::fs::remove_file(&alias);
    std::os::unix::fs::symlink(&input, &alias).unwrap();
    fails(
        &[
            "eval",
            i,
            "--samples",
            "5",
            "--backend",
            "cpu",
            "-o",
            alias.to_str().unwrap(),
        ],
        "is the input file",
    );
    assert_eq!(std::fs::read(&input).unwrap(), before);
    // eval writes JSON only; a missing folder is found before the work.
    let csv = tmp("safe-eval.csv");
    fails(
        &[
            "eval",
            i,
            "--samples",
            "5",
            "--backend",
            "cpu",
            "-o",
            csv.to_str().unwrap(),
        ],
        "eval writes JSON",
    );
    assert!(!csv.exists());
    let missing = tmp("no-such-folder").join("out.json");
    fails(
        &[
            "tessellate",
            i,
            "--samples",
            "5",
            "--backend",
            "cpu",
            "-o",
            missing.to_str().unwrap(),
        ],
        "does not exist",
    );
    // A 0600 output stays 0600; a symlinked output is written through.
    use std::os::unix::fs::PermissionsExt;
    let out = tmp("safe-out.json");
    std::fs::write(&out, b"old").unwrap();
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o600)).unwrap();
    let link = tmp("safe-link.json");
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink(&out, &link).unwrap();
    succeeds(&[
        "tessellate",
        i,
        "--samples",
        "5",
        "--backend",
        "cpu",
        "-o",
        link.to_str().unwrap(),
    ]);
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(std::fs::read_to_string(&out)
        .unwrap()
        .contains("\"segments\""));
    assert_eq!(
        std::fs::metadata(&out).unwrap().permissions().mode() & 0o777,
        0o600
    );
    // A standard output that cannot take the bytes is an error, not a silent success.
    let full = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!(
            "'{}' eval '{i}' --samples 5 --backend cpu > /dev/full",
            env!("CARGO_BIN_EXE_casteljau")
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&full.stderr);
    assert_eq!(
        full.status.code(),
        Some(2),
        "a full stdout must fail: {err}"
    );
    assert!(err.contains("<stdout>"), "{err}");
}

#[test]
fn values_f32_cannot_hold_are_errors_not_null_points() {
    // All-zero weights: no point is defined, on either backend and either path.
    let zero = write(
        "zero-weights.json",
        r#"{"segments": [{"points": [[0, 0], [1, 2], [3, 2]], "weights": [0, 0, 0]}]}"#,
    );
    let z = zero.to_str().unwrap();
    fails(
        &["eval", z, "--samples", "3", "--backend", "cpu"],
        "every weight is 0",
    );
    fails(
        &["tessellate", z, "--tolerance", "0.1", "--backend", "cpu"],
        "every weight is 0",
    );
    if common::gpu("values_f32_cannot_hold_are_errors_not_null_points").is_none() {
        return;
    }
    fails(&["eval", z, "--samples", "3"], "every weight is 0");
    // A coordinate beyond f32: an error naming segment and point, with the f64 backend as hint.
    let huge = write(
        "huge.json",
        r#"{"segments": [{"points": [[0, 0], [1, 2]]}, {"points": [[0, 0], [1e300, 2], [3, 2]]}]}"#,
    );
    let h = huge.to_str().unwrap();
    for args in [
        vec!["eval", h, "--samples", "3"],
        vec!["tessellate", h, "--samples", "3", "-o", "/dev/null"],
        vec!["tessellate", h, "--tolerance", "0.5"],
    ] {
        fails(
            &args,
            "segment 1: homogeneous coordinate of control point 1",
        );
        fails(&args, "--backend cpu");
    }
    // Tiny weights (f32-subnormal as given) are rescaled, not rounded away: GPU = CPU.
    let tiny = write(
        "tiny-weights.json",
        r#"{"segments": [{"points": [[0, 0], [1, 2], [3, 2]], "weights": [1e-40, 2e-40, 1e-40]}]}"#,
    );
    let t = tiny.to_str().unwrap();
    let gpu = json(&casteljau(&["eval", t, "--samples", "5"]));
    let cpu = json(&casteljau(&[
        "eval",
        t,
        "--samples",
        "5",
        "--backend",
        "cpu",
    ]));
    let pts = |v: &serde_json::Value| -> Vec<f64> {
        v["segments"][0]["points"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|p| p.as_array().unwrap().iter().map(|c| c.as_f64().unwrap()))
            .collect()
    };
    for (g, c) in pts(&gpu).iter().zip(pts(&cpu)) {
        assert!((g - c).abs() < 1e-5, "GPU {g} vs CPU {c}");
    }
}

#[test]
fn input_and_option_mistakes_get_messages_that_name_them() {
    // A UTF-8 byte-order mark is skipped; `-` reads standard input.
    let bom = tmp("bom.json");
    std::fs::write(
        &bom,
        b"\xef\xbb\xbf{\"segments\": [{\"points\": [[0, 0], [1, 1]]}]}",
    )
    .unwrap();
    let out = casteljau(&[
        "eval",
        bom.to_str().unwrap(),
        "--samples",
        "2",
        "--backend",
        "cpu",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    use std::io::Write;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_casteljau"))
        .args(["eval", "-", "--samples", "3", "--backend", "cpu"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(SEGMENTS.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    assert_eq!(json(&out)["segments"].as_array().unwrap().len(), 4);
    // Endless or huge inputs are refused by size, not read into memory.
    fails(
        &["eval", "/dev/zero", "--samples", "2", "--backend", "cpu"],
        "input limit",
    );
    // Options that do not apply, and bad values, are named.
    let seg = write("mistakes.json", SEGMENTS);
    let s = seg.to_str().unwrap();
    fails(
        &[
            "tessellate",
            s,
            "--samples",
            "3",
            "--max-vertices",
            "5",
            "--backend",
            "cpu",
        ],
        "max-vertices: applies to adaptive tessellation",
    );
    fails(
        &["eval", s, "--backend", "cpu"],
        "--samples <SAMPLES>|--t <T>",
    );
    fails(
        &["bench", "--no-gpu", "--repeats", "4294967295"],
        "need 1 to 1000",
    );
    let dims = write(
        "dims.json",
        r#"{"segments": [{"points": [[0, 0, 1, 2], [1, 1]]}]}"#,
    );
    fails(
        &[
            "eval",
            dims.to_str().unwrap(),
            "--samples",
            "2",
            "--backend",
            "cpu",
        ],
        "control point 0 has 4 coordinates, expected 2 (points are [x, y] or [x, y, z]",
    );
    let one = write("one.json", r#"{"segments": [{"points": [[0], [1, 1]]}]}"#);
    fails(
        &[
            "eval",
            one.to_str().unwrap(),
            "--samples",
            "2",
            "--backend",
            "cpu",
        ],
        "has 1 coordinate,",
    );
    // More vertices in all than the kernels index: an error before any work or output. (Any
    // count below that streams to the output in bounded memory; see `eval_streams_*`.)
    let two = write(
        "two.json",
        r#"{"segments": [{"points": [[0, 0], [1, 2], [3, 0]]}, {"points": [[0, 0], [1, 1]]}]}"#,
    );
    fails(
        &[
            "eval",
            two.to_str().unwrap(),
            "--samples",
            "4294967295",
            "--backend",
            "cpu",
            "-o",
            "/dev/null",
        ],
        "8589934590 vertices in all exceed",
    );
}

#[test]
fn eval_streams_large_outputs_in_bounded_memory() {
    // 3 M vertices of one cubic: ~170 MB of JSON, produced a block at a time. Holding the
    // result would take ~100 MB of samples and, as a JSON tree, over 1 GB.
    let f = write(
        "big-input.json",
        r#"{"segments": [{"points": [[0, 0], [1, 2], [3, 2], [4, 0]]}]}"#,
    );
    let out = tmp("big.json");
    let n = 3_000_000;
    let (status, err, rss) = common::casteljau_peak_rss(&[
        "eval",
        f.to_str().unwrap(),
        "--samples",
        &n.to_string(),
        "--backend",
        "cpu",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(status.success(), "{}", String::from_utf8_lossy(&err));
    let len = std::fs::metadata(&out).unwrap().len();
    eprintln!("eval --samples {n}: {len} bytes written, peak RSS {rss} bytes");
    assert!(len > 150_000_000, "{len} bytes");
    assert!(
        rss < 80_000_000,
        "peak RSS {rss} bytes for a {len}-byte output: the output is not streamed"
    );
    // The document is whole: it ends with the last point, (4, 0) at t = 1.
    let bytes = std::fs::read(&out).unwrap();
    assert!(bytes.starts_with(b"{\"segments\":[{\"t\":[0.0,"));
    assert!(bytes.ends_with(b",[4.0,0.0]]}]}\n"));
    let _ = std::fs::remove_file(&out);
}

#[test]
fn segments_split_into_blocks_match_the_reference() {
    use casteljau::{evaluate_cpu, AttributeSet, Request};
    // Over two blocks of 2^18 vertices: the split segment (in the middle) is written a block at
    // a time, one pass per JSON member; its neighbours are whole.
    let text = r#"{"segments": [
      {"points": [[0, 0], [1, 1]]},
      {"points": [[0, 0], [1, 2], [3, 2], [4, 0]], "weights": [1, 2, 0.5, 1], "interval": [1, 3]},
      {"points": [[0, 0, 0], [1, 2, 3], [2, 0, 1]]}
    ]}"#;
    let f = write("split.json", text);
    let segments = vec![
        casteljau::Segment::Polynomial(
            casteljau::BezierCurve::new_2d(&[glam::DVec2::ZERO, glam::DVec2::ONE]).unwrap(),
        ),
        casteljau::Segment::Rational(
            casteljau::RationalBezier::with_interval_from(
                [[0.0, 0.0], [1.0, 2.0], [3.0, 2.0], [4.0, 0.0]]
                    .map(|[x, y]| glam::DVec3::new(x, y, 0.0))
                    .to_vec(),
                vec![1.0, 2.0, 0.5, 1.0],
                casteljau::Dim::Two,
                1.0,
                3.0,
            )
            .unwrap(),
        ),
        casteljau::Segment::Polynomial(
            casteljau::BezierCurve::new_3d(&[
                glam::DVec3::ZERO,
                glam::DVec3::new(1.0, 2.0, 3.0),
                glam::DVec3::new(2.0, 0.0, 1.0),
            ])
            .unwrap(),
        ),
    ];
    let n: usize = 600_001;
    let attributes = AttributeSet {
        tangent: true,
        curvature: true,
        ..AttributeSet::NONE
    };
    let reference = evaluate_cpu(
        &segments,
        &Request::uniform(n as u32).attributes(attributes),
    )
    .unwrap();
    let out = tmp("split-out.json");
    succeeds(&[
        "tessellate",
        f.to_str().unwrap(),
        "--samples",
        &n.to_string(),
        "--attributes",
        "tangent,curvature",
        "--backend",
        "cpu",
        "-o",
        out.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let vectors = |x: &serde_json::Value| -> Vec<Vec<f64>> {
        x.as_array()
            .unwrap()
            .iter()
            .map(|p| {
                p.as_array()
                    .unwrap()
                    .iter()
                    .map(|c| c.as_f64().unwrap())
                    .collect()
            })
            .collect()
    };
    // serde_json reads floats to within an ulp or so (no `float_roundtrip`): compare at 1e-14.
    let close = |what: &str, got: &[f64], want: &[f64]| {
        assert_eq!(got.len(), want.len(), "{what}: count");
        let worst = got
            .iter()
            .zip(want)
            .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
            .fold(0.0, f64::max);
        assert!(worst < 1e-14, "{what}: off by {worst:e}");
    };
    let scalars = |x: &serde_json::Value| -> Vec<f64> {
        x.as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_f64().unwrap())
            .collect()
    };
    for (i, r) in reference.segments.iter().enumerate() {
        let s = &v["segments"][i];
        let dim = if i == 2 { 3 } else { 2 };
        let flat = |v: &[glam::DVec3]| -> Vec<f64> {
            v.iter()
                .flat_map(|p| p.to_array()[..dim].to_vec())
                .collect()
        };
        close(&format!("segment {i}: t"), &scalars(&s["t"]), &r.t);
        let points: Vec<f64> = vectors(&s["points"]).concat();
        close(&format!("segment {i}: points"), &points, &flat(&r.points));
        let tangent: Vec<f64> = vectors(&s["tangent"]).concat();
        close(
            &format!("segment {i}: tangents"),
            &tangent,
            &flat(r.tangent.as_ref().unwrap()),
        );
        let k = scalars(&s["curvature"]);
        close(
            &format!("segment {i}: curvature"),
            &k,
            r.curvature.as_ref().unwrap(),
        );
    }
    // Forward differencing steps from the exact start of each block: within 1e-9 of de Casteljau.
    succeeds(&[
        "eval",
        f.to_str().unwrap(),
        "--samples",
        &n.to_string(),
        "--method",
        "forward",
        "--backend",
        "cpu",
        "-o",
        out.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    for (i, r) in reference.segments.iter().enumerate() {
        let got = vectors(&v["segments"][i]["points"]);
        assert_eq!(got.len(), n);
        for (g, p) in got.iter().zip(&r.points) {
            for (a, b) in g.iter().zip(p.to_array()) {
                assert!((a - b).abs() < 1e-9, "segment {i}: forward {a} vs {b}");
            }
        }
    }
    // CSV and binary: every vertex once, numbered within its segment.
    let samples_to = |o: &Path| {
        succeeds(&[
            "tessellate",
            f.to_str().unwrap(),
            "--samples",
            &n.to_string(),
            "--backend",
            "cpu",
            "-o",
            o.to_str().unwrap(),
        ])
    };
    let csv = tmp("split-out.csv");
    samples_to(&csv);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 1 + 3 * n);
    let last_of_split = format!("\n1,{},3,4,0,0\n", n - 1);
    assert!(
        text.contains(&last_of_split),
        "the split segment's last row"
    );
    let bin = tmp("split-out.bin");
    samples_to(&bin);
    let len = std::fs::metadata(&bin).unwrap().len() as usize;
    assert_eq!(len, 16 + 3 * 8 + 4 * n * (3 + 3 + 4));
    // The GPU backend streams the same way, one device and engine for every block.
    if common::gpu("segments_split_into_blocks_match_the_reference").is_some() {
        succeeds(&[
            "eval",
            f.to_str().unwrap(),
            "--samples",
            &n.to_string(),
            "-o",
            out.to_str().unwrap(),
        ]);
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
        for (i, r) in reference.segments.iter().enumerate() {
            let got = vectors(&v["segments"][i]["points"]);
            assert_eq!(got.len(), n);
            let worst = got
                .iter()
                .zip(&r.points)
                .flat_map(|(g, p)| g.iter().zip(p.to_array()).map(|(a, b)| (a - b).abs()))
                .fold(0.0, f64::max);
            assert!(worst < 1e-5, "segment {i}: GPU off by {worst:e}");
        }
    }
    for p in [out, csv, bin] {
        let _ = std::fs::remove_file(p);
    }
}

#[test]
fn adaptive_output_streams_in_batches_and_fails_whole() {
    use casteljau::tolerance::{flatten_cpu, FlattenOptions};
    // 3000 cubics: several batches (the first is 1024 segments). JSON equals the library's
    // result; the binary format (counts first, so two passes) agrees with it.
    let mut text = String::from(r#"{"segments": ["#);
    let mut segments = Vec::new();
    for i in 0..3000 {
        let k = i as f64;
        let p = [[0.0, 0.0], [k % 7.0, 3.0], [5.0, k % 11.0], [9.0, 1.0]];
        if i > 0 {
            text.push(',');
        }
        text.push_str(&format!(r#"{{"points": {p:?}}}"#));
        segments.push(casteljau::Segment::Polynomial(
            casteljau::BezierCurve::new_2d(&p.map(|[x, y]| glam::DVec2::new(x, y))).unwrap(),
        ));
    }
    text.push_str("]}");
    let f = write("many.json", &text);
    let want = flatten_cpu(&segments, &FlattenOptions::tolerance(0.01)).unwrap();
    let flatten_to = |o: &Path| {
        succeeds(&[
            "tessellate",
            f.to_str().unwrap(),
            "--tolerance",
            "0.01",
            "--backend",
            "cpu",
            "-o",
            o.to_str().unwrap(),
        ])
    };
    let out = tmp("many-out.json");
    flatten_to(&out);
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let got = v["segments"].as_array().unwrap();
    assert_eq!(got.len(), 3000);
    for (i, (g, w)) in got.iter().zip(&want.tessellation.segments).enumerate() {
        let n = g["points"].as_array().unwrap().len();
        assert_eq!(n, w.points.len(), "segment {i}: vertex count");
        let last = &g["points"][n - 1];
        let p = w.points[n - 1];
        assert!(
            (last[0].as_f64().unwrap() - p.x).abs() < 1e-12,
            "segment {i}"
        );
    }
    let bin = tmp("many-out.bin");
    flatten_to(&bin);
    let b = std::fs::read(&bin).unwrap();
    let u = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().unwrap()) as usize;
    let counts: Vec<usize> = (0..3000).map(|s| u(16 + 8 * s)).collect();
    let want_counts: Vec<usize> = want
        .tessellation
        .segments
        .iter()
        .map(|s| s.points.len())
        .collect();
    assert!(
        counts == want_counts,
        "binary header counts differ from the library's"
    );
    let total: usize = counts.iter().sum();
    assert_eq!(b.len(), 16 + 8 * 3000 + 4 * 3 * total, "t, x, y per vertex");
    // A segment far into the input over --max-vertices fails the run after earlier batches were
    // encoded: no file, and nothing on standard output (held until the end).
    let mut bad = text.strip_suffix("]}").unwrap().to_string();
    bad.push_str(r#",{"points": [[0, 0], [1000, 3000], [-2000, 900], [9, 1]]}]}"#);
    let f = write("many-bad.json", &bad);
    let none = tmp("many-bad-out.json");
    for o in [Some(none.to_str().unwrap()), None] {
        let mut args = vec![
            "tessellate",
            f.to_str().unwrap(),
            "--tolerance",
            "0.01",
            "--max-vertices",
            "64",
            "--backend",
            "cpu",
        ];
        args.extend(o.iter().flat_map(|o| ["-o", o]));
        fails(&args, "segment 3000:");
    }
    assert!(!none.exists(), "a failed run leaves no file");
    let _ = std::fs::remove_file(out);
    let _ = std::fs::remove_file(bin);
}

#[test]
fn tessellate_strokes_to_outline_polygons() {
    // A closed square (four joined lines) and a separate open quadratic.
    let input = write(
        "stroke.json",
        r#"{"segments": [
  {"points": [[0, 0], [10, 0]]}, {"points": [[10, 0], [10, 10]]},
  {"points": [[10, 10], [0, 10]]}, {"points": [[0, 10], [0, 0]]},
  {"points": [[20, 0], [25, 10], [30, 0]]}
]}"#,
    );
    let path = input.to_str().unwrap();
    let out = json(&succeeds(&[
        "tessellate",
        path,
        "--tolerance",
        "0.01",
        "--stroke-width",
        "2",
        "--join",
        "miter",
        "--cap",
        "square",
    ]));
    assert_eq!(out["fill_rule"], "nonzero");
    let rings: Vec<Vec<[f64; 2]>> = out["rings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
                .collect()
        })
        .collect();
    // The closed square gives two rings (outer and inner side), the quadratic one.
    assert_eq!(rings.len(), 3, "{rings:?}");
    let winding = |x: f64, y: f64| {
        let mut w = 0;
        for ring in &rings {
            for i in 0..ring.len() {
                let (a, b) = (ring[i], ring[(i + 1) % ring.len()]);
                let cross = (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]);
                if a[1] <= y && b[1] > y && cross > 0.0 {
                    w += 1;
                } else if a[1] > y && b[1] <= y && cross < 0.0 {
                    w -= 1;
                }
            }
        }
        w
    };
    // Inside the pen along an edge, at a mitered corner, outside, and the hole of the square.
    for (x, y, inside) in [
        (5.0, 0.9, true),
        (-0.9, -0.9, true),
        (5.0, 1.1, false),
        (5.0, 5.0, false),
        (25.0, 5.0, true),
        (18.5, 0.0, false),
    ] {
        assert_eq!(winding(x, y) != 0, inside, "({x}, {y})");
    }
    // CSV and SVG too; bad pens and formats are errors naming the option.
    let csv = tmp("stroke.csv");
    succeeds(&[
        "tessellate",
        path,
        "--tolerance",
        "0.1",
        "--stroke-width",
        "1",
        "--dash",
        "2,1",
        "-o",
        csv.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("ring,vertex,x,y\n") && text.lines().count() > 40);
    fails(
        &[
            "tessellate",
            path,
            "--tolerance",
            "0.1",
            "--stroke-width",
            "0",
        ],
        "stroke-width",
    );
    fails(
        &[
            "tessellate",
            path,
            "--tolerance",
            "0.1",
            "--stroke-width",
            "1",
            "--dash",
            "1,-1",
        ],
        "dash",
    );
    fails(
        &[
            "tessellate",
            path,
            "--tolerance",
            "0.1",
            "--stroke-width",
            "1",
            "--miter-limit",
            "0.5",
        ],
        "miter-limit",
    );
    let bin = tmp("stroke.bin");
    fails(
        &[
            "tessellate",
            path,
            "--tolerance",
            "0.1",
            "--stroke-width",
            "1",
            "-o",
            bin.to_str().unwrap(),
        ],
        "polygons",
    );
    assert!(!bin.exists());
    let space = write(
        "space.json",
        r#"{"segments": [{"points": [[0, 0, 0], [1, 1, 1]]}]}"#,
    );
    fails(
        &[
            "tessellate",
            space.to_str().unwrap(),
            "--tolerance",
            "0.1",
            "--stroke-width",
            "1",
        ],
        "segment 0",
    );
}

/// Batch mode: files and a folder into one output folder, one PNG per SVG (a folder's files
/// keep their relative paths); a broken file is reported and skipped, the others written, and
/// the exit status says that one failed.
#[test]
fn raster_batch_renders_many_files_and_reports_each_failure() {
    let square = r#"<svg xmlns="http://www.w3.org/2000/svg" width="20" height="10"><rect width="10" height="10" fill="red"/></svg>"#;
    let a = write("batch-a.svg", square);
    let folder = common::tmp("batch-in");
    std::fs::create_dir_all(folder.join("sub")).unwrap();
    std::fs::write(folder.join("b.svg"), square).unwrap();
    std::fs::write(folder.join("sub/c.svg"), square).unwrap();
    std::fs::write(folder.join("broken.svg"), "<svg").unwrap();
    std::fs::write(folder.join("notes.txt"), "not an svg").unwrap();
    // Too large to draw at 40 px wide: the error names the file, which the size check does not
    // know.
    std::fs::write(
        folder.join("huge.svg"),
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="1" height="100000"/>"#,
    )
    .unwrap();
    // A link back up the tree: each real folder is searched once.
    std::os::unix::fs::symlink("..", folder.join("sub/up")).unwrap();
    // A subfolder whose only file fails: no empty folder in the output.
    std::fs::create_dir_all(folder.join("bad")).unwrap();
    std::fs::write(folder.join("bad/broken.svg"), "<svg").unwrap();
    let out = common::tmp("batch-out");
    let o = common::casteljau(&[
        "raster",
        a.to_str().unwrap(),
        folder.to_str().unwrap(),
        "-o",
        &format!("{}/", out.display()),
        "--backend",
        "cpu",
        "--width",
        "40",
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("broken.svg"), "{stderr}");
    assert!(stderr.contains("huge.svg: invalid size"), "{stderr}");
    assert!(stderr.contains("rendered 3 of 6 files"), "{stderr}");
    for name in ["batch-a.png", "b.png", "sub/c.png"] {
        let img = image::open(out.join(name)).unwrap().to_rgba8();
        assert_eq!(img.dimensions(), (40, 20), "{name}");
        assert_eq!(img.get_pixel(5, 5).0, [255, 0, 0, 255], "{name}");
        assert_eq!(img.get_pixel(30, 5).0, [255, 255, 255, 255], "{name}");
    }
    // Nothing written for the broken file, no temporary left behind.
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    let mut sorted = names.clone();
    sorted.sort();
    assert_eq!(sorted, ["b.png", "batch-a.png", "sub"], "{names:?}");
    // Two inputs that would write the same file are refused before any work.
    let twin = common::tmp("batch-twin");
    std::fs::create_dir_all(&twin).unwrap();
    std::fs::write(twin.join("batch-a.svg"), square).unwrap();
    let o = common::casteljau(&[
        "raster",
        a.to_str().unwrap(),
        twin.join("batch-a.svg").to_str().unwrap(),
        "-o",
        common::tmp("batch-twin-out").to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("would both be written"), "{stderr}");
    assert!(!common::tmp("batch-twin-out").exists());
}
