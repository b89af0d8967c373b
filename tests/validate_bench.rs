//! `casteljau validate` and `casteljau bench`: exit codes, report schema, plots, bad input.

mod common;

use std::process::Output;

use common::{casteljau, tmp};

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// `casteljau bench ARGS --repeats 1 --json`: exit 0 and the report.
fn bench_json(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["bench"];
    all.extend_from_slice(args);
    all.extend(["--repeats", "1", "--json"]);
    let out = casteljau(&all);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

#[test]
fn validate_passes_and_writes_a_report_and_a_plot() {
    if common::gpu("validate_passes").is_none() {
        return;
    }
    let (report, plot) = (tmp("report.json"), tmp("plot.png"));
    let out = casteljau(&[
        "validate",
        "--random",
        "300",
        "--seed",
        "5",
        "--samples",
        "33",
        "--threshold",
        "forward-classic=bound",
        "--report",
        report.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("PASS"), "{table}");
    assert!(
        table.contains("| de_casteljau | 1–31 (all) | 300 |"),
        "{table}"
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(v["pass"], true);
    assert_eq!(v["input"]["segments"], 300);
    assert!(v["adapter"]["name"].as_str().is_some_and(|s| !s.is_empty()));
    assert_eq!(v["versions"]["wgpu"], "30");
    let kernels: Vec<&str> = v["kernels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k["kernel"].as_str().unwrap())
        .collect();
    assert_eq!(
        kernels,
        [
            "de_casteljau",
            "horner",
            "forward_classic",
            "forward_chunked"
        ]
    );
    for k in v["kernels"].as_array().unwrap() {
        let all = &k["overall"];
        for key in [
            "max_abs",
            "p999_abs",
            "max_rel",
            "p999_rel",
            "max_ulps",
            "p999_ulps",
        ] {
            assert!(all[key].as_f64().unwrap() >= 0.0, "{key} in {k}");
        }
        assert!(all["p999_rel"].as_f64() <= all["max_rel"].as_f64());
        assert_eq!(k["max_rel_by_degree"].as_array().unwrap().len(), 32);
        assert_eq!(k["worst_along_t"].as_array().unwrap().len(), 33);
    }
    // de Casteljau in f32 stays far below its documented 1e-5 relative bound.
    let dc = v["kernels"][0]["overall"]["max_rel"].as_f64().unwrap();
    assert!(dc > 0.0 && dc < 1e-5, "{dc}");
    let a = &v["adaptive"];
    assert!(a["not_run"].is_null());
    let worst = a["overall"]["max_deviation_over_tolerance"]
        .as_f64()
        .unwrap();
    assert!(worst > 0.5 && worst <= 1.0, "{worst}");
    assert_eq!(a["overall"]["segments"], 300);
    let img = image::open(&plot).expect("decodable PNG").to_rgb8();
    assert_eq!(img.dimensions(), casteljau::validate::plot::SIZE);
    // Not blank: the plot has dark text and coloured series.
    let dark = img.pixels().filter(|p| p.0.iter().all(|c| *c < 80)).count();
    let blue = img.pixels().filter(|p| p.0 == [31, 119, 180]).count();
    assert!(dark > 1000 && blue > 100, "dark {dark}, blue {blue}");
}

#[test]
fn validate_exits_1_when_a_threshold_is_exceeded() {
    if common::gpu("validate_exceeded").is_none() {
        return;
    }
    let report = tmp("fail.json");
    let out = casteljau(&[
        "validate",
        "--random",
        "60",
        "--max-degree",
        "5",
        "--samples",
        "17",
        "--threshold",
        "horner=1e-12",
        "--threshold",
        "forward-classic=bound",
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("FAIL") && table.contains("horner: "),
        "{table}"
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(v["pass"], false);
    assert_eq!(v["kernels"][1]["pass"], false);
    assert_eq!(v["kernels"][0]["pass"], true);
    let listed = v["kernels"][1]["exceeding"].as_array().unwrap();
    assert!(!listed.is_empty() && listed.len() <= casteljau::validate::LISTED);
    assert_eq!(v["failures"].as_array().unwrap().len(), 1);
}

#[test]
fn validate_defaults_pass_a_correct_gpu_and_hold_classic_forward_differencing_to_its_bound() {
    // The defaults hold the stable kernels to 1e-5 relative and classic forward differencing
    // (one anchor per segment, the unstable reference) to its documented bound: a default run
    // on a correct device exits 0. Held to 1e-5, classic forward differencing cannot meet it
    // above low degrees, and the run says so with exit 1.
    if common::gpu("validate_defaults").is_none() {
        return;
    }
    let out = casteljau(&["validate", "--random", "80", "--samples", "65"]);
    let table = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{table}{}", stderr(&out));
    assert!(
        table.contains("documented bound (rel) | threshold"),
        "{table}"
    );
    assert!(
        table.contains("| forward_classic (unstable reference) |") && table.contains("PASS"),
        "{table}"
    );
    let strict = casteljau(&[
        "validate",
        "--random",
        "80",
        "--samples",
        "65",
        "--threshold",
        "forward-classic=1e-5",
    ]);
    assert_eq!(strict.status.code(), Some(1), "{}", stderr(&strict));
    let table = String::from_utf8_lossy(&strict.stdout);
    let fail = table.split("FAIL:").nth(1).unwrap_or_default();
    assert!(
        fail.contains("forward_classic: ") && fail.contains("threshold 1e-5"),
        "{table}"
    );
    for k in ["de_casteljau: ", "horner: ", "forward_chunked: "] {
        assert!(!fail.contains(k), "{k} should meet 1e-5: {table}");
    }
    let bad = casteljau(&["validate", "--random", "5", "--threshold", "adaptive=bound"]);
    assert_eq!(bad.status.code(), Some(2), "{}", stderr(&bad));
}

#[test]
fn validate_reads_a_segments_file_and_reports_large_offsets() {
    if common::gpu("validate_file").is_none() {
        return;
    }
    let f = tmp("segs.json");
    std::fs::write(
        &f,
        r#"{"segments": [
          {"points": [[0, 0], [1, 2], [3, 2], [4, 0]]},
          {"points": [[1, 0], [1, 1], [0, 1]], "weights": [1, 0.7071067811865476, 1]}
        ]}"#,
    )
    .unwrap();
    let out = casteljau(&["validate", f.to_str().unwrap(), "--samples", "9"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    // At offset 1e7 the f32 spacing is 1: the tolerance 0.01 cannot be guaranteed, which the
    // report says instead of failing.
    let report = tmp("offset.json");
    let out = casteljau(&[
        "validate",
        "--random",
        "20",
        "--max-degree",
        "3",
        "--offset",
        "1e7",
        "--tolerance",
        "0.01",
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(
        out.status.code().is_some_and(|c| c <= 1),
        "{}",
        stderr(&out)
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let why = v["adaptive"]["not_run"].as_str().expect("not run");
    assert!(why.contains("below what f32"), "{why}");
    assert!(v["input"]["max_coordinate"].as_f64().unwrap() > 9e6);
}

#[test]
fn validate_and_bench_reject_bad_input_with_exit_2() {
    let missing = tmp("missing.json");
    let bad_json = tmp("bad.json");
    std::fs::write(&bad_json, "{\"segments\": [{\"points\": [[0, 0]]}]}").unwrap();
    let report_txt = tmp("report.txt");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["validate", missing.to_str().unwrap()], "missing.json"),
        (
            vec!["validate", bad_json.to_str().unwrap()],
            "at least 2 control points",
        ),
        (vec!["validate", "--random", "0"], "random"),
        (vec!["validate", "--max-degree", "40"], "degree"),
        (
            vec!["validate", "--min-degree", "5", "--max-degree", "3"],
            "degree",
        ),
        (vec!["validate", "--rational", "1.5"], "rational"),
        (vec!["validate", "--dims", "4"], "dims"),
        (vec!["validate", "--scale", "-1"], "scale"),
        (vec!["validate", "--offset", "inf"], "offset"),
        (vec!["validate", "--samples", "1"], "samples"),
        (vec!["validate", "--threshold", "horner"], "KERNEL=VALUE"),
        (
            vec!["validate", "--threshold", "simd=1e-3"],
            "unknown kernel",
        ),
        (vec!["validate", "--threshold", "horner=-1"], "horner"),
        (vec!["validate", "--tolerance", "0"], "tolerance"),
        (
            vec!["validate", "--report", report_txt.to_str().unwrap()],
            ".json",
        ),
        (vec!["validate", "--plot", "x.jpg"], ".png"),
        (vec!["bench", missing.to_str().unwrap()], "missing.json"),
        (vec!["bench", "--tolerance", "-1"], "tolerance"),
        (vec!["bench", "--samples", "0"], "samples"),
        (vec!["bench", "--repeats", "0"], "repeats"),
        (vec!["bench", "--max-degree", "0"], "degree"),
        (
            vec!["bench", "--outlines", missing.to_str().unwrap()],
            "missing.json",
        ),
    ];
    for (args, needle) in cases {
        let out = casteljau(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        let err = stderr(&out);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    assert!(!report_txt.exists());
}

#[test]
fn bench_json_has_every_row() {
    let gpu = common::gpu("bench_json").is_some();
    let mut args = vec!["--random", "400"];
    if !gpu {
        args.push("--no-gpu");
    }
    let v = bench_json(&args);
    assert!(v["machine"]["threads"].as_u64().unwrap() >= 1);
    let rows = v["rows"].as_array().unwrap();
    let names: Vec<String> = rows
        .iter()
        .map(|r| format!("{} {} {}", r["section"], r["backend"], r["name"]).replace('"', ""))
        .collect();
    let mut expected = vec![];
    if gpu {
        expected.extend([
            "uniform gpu trivial write kernel (fill)",
            "uniform gpu de Casteljau",
            "uniform gpu Horner",
            "uniform gpu forward differencing, chunked",
            "uniform gpu forward differencing, classic",
            "frame gpu warm frame: prepare (packed curves) + record, de Casteljau",
            "uniform gpu de Casteljau, vec2 positions",
            "uniform gpu Horner, vec2 positions",
            "uniform gpu forward differencing, chunked, vec2 positions",
            "uniform gpu forward differencing, classic, vec2 positions",
        ]);
    }
    expected.extend([
        "uniform cpu f64 reference, de Casteljau",
        "uniform cpu f64 reference, de Casteljau",
    ]);
    if gpu {
        expected.extend([
            "adaptive gpu casteljau adaptive",
            "frame gpu adaptive warm frame for drawing: prepare (packed curves) + record, host time per curve",
            "frame gpu adaptive warm frame for drawing: prepare (mixed kinds) + record, host time per curve",
        ]);
    }
    expected.push("adaptive cpu casteljau adaptive, f64");
    // The scalar lanes row, where this CPU has SIMD lanes to compare with.
    let simd = casteljau::tolerance::simd_lanes(casteljau::tolerance::SimdLanes::Widest) > 1;
    if simd {
        expected.push("adaptive cpu casteljau adaptive, f64, scalar lanes");
    }
    expected.extend([
        "adaptive cpu casteljau adaptive, f64",
        "adaptive cpu kurbo::flatten",
        "adaptive cpu lyon_geom",
        "adaptive cpu casteljau adaptive, f64, into one buffer",
        "adaptive cpu casteljau adaptive, f64, into one buffer, all threads",
        "adaptive cpu lyon_geom, into one buffer",
    ]);
    if gpu {
        expected.push("stroke gpu casteljau stroke (triangles)");
    }
    expected.extend([
        "stroke cpu casteljau stroke, f64 (lines)",
        "stroke cpu lyon StrokeTessellator (triangles)",
        "stroke cpu lyon StrokeTessellator, all curves at once (triangles)",
        "stroke cpu kurbo::stroke + flatten (lines)",
    ]);
    assert_eq!(names, expected);
    for f in rows.iter().filter(|r| r["section"] == "frame") {
        assert_eq!(
            f["gpu_objects_created"], 0,
            "a warm frame reuses every buffer: {f}"
        );
        assert!(f["cpu_seconds"].as_f64().unwrap() > 0.0, "{f}");
    }
    for r in rows {
        assert!(r["seconds"].as_f64().unwrap() > 0.0, "{r}");
        assert!(r["segments_per_s"].as_f64().unwrap() > 0.0, "{r}");
        let vertices = r["vertices"].as_u64().unwrap();
        if r["section"] == "uniform" {
            assert_eq!(vertices, 400 * 64, "{r}");
        }
    }
    if gpu {
        assert_eq!(rows[0]["eta"].as_f64(), Some(1.0));
        assert!(rows[1]["eta"].as_f64().unwrap() > 0.0);
        assert!(v["adapter"]["name"].is_string());
    }
    // Our adaptive rows hold the tolerance; lyon (Wang's bound) does too, with more lines.
    let ours = rows
        .iter()
        .find(|r| r["name"] == "casteljau adaptive, f64")
        .unwrap();
    let lyon = rows.iter().find(|r| r["name"] == "lyon_geom").unwrap();
    // The scalar lanes place the same vertices as the widest.
    if simd {
        let scalar = rows
            .iter()
            .find(|r| r["name"] == "casteljau adaptive, f64, scalar lanes")
            .unwrap();
        for key in [
            "vertices",
            "lines_per_curve",
            "worst_deviation_over_tolerance",
        ] {
            assert_eq!(scalar[key], ours[key], "{key}");
        }
    }
    // lyon's strokes in one call: the same triangles as curve by curve.
    assert_eq!(
        by_name_row(
            rows,
            "lyon StrokeTessellator, all curves at once (triangles)"
        )["vertices"],
        by_name_row(rows, "lyon StrokeTessellator (triangles)")["vertices"]
    );
    // Into one buffer: the same vertices as each one's row.
    let by_name = |n: &str| by_name_row(rows, n);
    for (one, each) in [
        ("casteljau adaptive, f64, into one buffer", ours),
        (
            "casteljau adaptive, f64, into one buffer, all threads",
            ours,
        ),
        ("lyon_geom, into one buffer", lyon),
    ] {
        for key in [
            "vertices",
            "lines_per_curve",
            "worst_deviation_over_tolerance",
        ] {
            assert_eq!(by_name(one)[key], each[key], "{one}: {key}");
        }
    }
    assert!(ours["worst_deviation_over_tolerance"].as_f64().unwrap() <= 1.0);
    assert!(lyon["lines_per_curve"].as_f64() > ours["lines_per_curve"].as_f64());
    // So do our strokes (round joins and caps against the exact distance).
    for r in rows.iter().filter(|r| {
        r["section"] == "stroke" && r["name"].as_str().unwrap().starts_with("casteljau")
    }) {
        assert!(
            r["worst_deviation_over_tolerance"].as_f64().unwrap() <= 1.0,
            "{r}"
        );
        assert!(r["lines_per_curve"].as_f64().unwrap() > 2.0, "{r}");
    }
}

/// The row of the bench's JSON named `name`.
fn by_name_row<'a>(rows: &'a [serde_json::Value], name: &str) -> &'a serde_json::Value {
    rows.iter()
        .find(|r| r["name"] == name)
        .unwrap_or_else(|| panic!("no row {name}"))
}

#[test]
fn bench_table_names_machine_and_leaves_out_peers_for_rational_input() {
    let out = casteljau(&[
        "bench",
        "--random",
        "50",
        "--repeats",
        "1",
        "--rational",
        "--no-gpu",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.starts_with("machine: "), "{table}");
    assert!(
        table.contains("| adaptive | casteljau adaptive, f64 |"),
        "{table}"
    );
    assert!(!table.contains("lyon_geom |"), "{table}");
    assert!(
        table.contains("kurbo and lyon_geom rows left out"),
        "{table}"
    );
}

#[test]
fn bench_runs_only_the_sections_asked_for() {
    let v = bench_json(&[
        "--random",
        "50",
        "--no-gpu",
        "--sections",
        "stroke,adaptive",
    ]);
    let sections: Vec<&str> = v["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["section"].as_str().unwrap())
        .collect();
    // In the table's order, whatever the order asked.
    let first_stroke = sections.iter().position(|s| *s == "stroke").unwrap();
    assert!(
        sections[..first_stroke].iter().all(|s| *s == "adaptive"),
        "{sections:?}"
    );
    assert!(
        sections[first_stroke..].iter().all(|s| *s == "stroke"),
        "{sections:?}"
    );
    assert!(first_stroke > 0, "{sections:?}");
    let out = casteljau(&["bench", "--sections", "fills"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("fills"), "{}", stderr(&out));
    // An unknown shader variant is named, with the ones there are.
    let out = casteljau(&["bench", "--no-gpu", "--without", "cubic,wide-blocks"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("\"wide-blocks\"") && stderr(&out).contains("polynomial-walk"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn raster_writes_pngs_and_rejects_bad_input_with_exit_2() {
    let svg = tmp("in.svg");
    std::fs::write(
        &svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="40" height="20"><circle cx="10" cy="10" r="8" fill="red"/><text>drawn</text></svg>"#,
    )
    .unwrap();
    let empty = tmp("empty.svg");
    std::fs::write(
        &empty,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="12" height="7"/>"#,
    )
    .unwrap();
    let broken = tmp("broken.svg");
    std::fs::write(&broken, "<svg><g></svg>").unwrap();
    let font = tmp("font.ttf");
    std::fs::write(&font, b"not a font").unwrap();
    let png = tmp("out.png");
    // The CPU backend always runs; the GPU one where an adapter exists.
    let mut backends = vec!["cpu"];
    if common::gpu("raster_cli").is_some() {
        backends.push("gpu");
    }
    for b in backends {
        let out = casteljau(&[
            "raster",
            svg.to_str().unwrap(),
            "-o",
            png.to_str().unwrap(),
            "--scale",
            "2",
            "--backend",
            b,
        ]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        // The text is drawn (with the fonts the binary embeds), above the canvas at y = 0.
        assert!(!stderr(&out).contains("warning: "), "{}", stderr(&out));
        let img = image::open(&png).unwrap().to_rgba8();
        assert_eq!(img.dimensions(), (80, 40));
        assert_eq!(img.get_pixel(20, 20).0, [255, 0, 0, 255]);
        assert_eq!(img.get_pixel(70, 5).0, [255, 255, 255, 255]);
        let out = casteljau(&[
            "raster",
            empty.to_str().unwrap(),
            "-o",
            png.to_str().unwrap(),
            "--background",
            "transparent",
            "--backend",
            b,
        ]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        let img = image::open(&png).unwrap().to_rgba8();
        assert_eq!(img.dimensions(), (12, 7));
        assert!(img.pixels().all(|p| p.0[3] == 0));
    }
    let f = epaint_default_fonts::UBUNTU_LIGHT;
    let ubuntu = tmp("ubuntu.ttf");
    std::fs::write(&ubuntu, f).unwrap();
    let out = casteljau(&[
        "raster",
        "--font",
        ubuntu.to_str().unwrap(),
        "--text",
        "Hi",
        "--size",
        "30",
        "-o",
        png.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let img = image::open(&png).unwrap().to_rgba8();
    assert!(img.pixels().any(|p| p.0[0] < 50), "the text is drawn");

    let missing = tmp("missing.svg");
    let bad_out = tmp("never.png");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "raster",
                missing.to_str().unwrap(),
                "-o",
                bad_out.to_str().unwrap(),
            ],
            "missing.svg",
        ),
        (
            vec![
                "raster",
                broken.to_str().unwrap(),
                "-o",
                bad_out.to_str().unwrap(),
            ],
            "broken.svg",
        ),
        (
            vec![
                "raster",
                "--font",
                font.to_str().unwrap(),
                "--text",
                "a",
                "-o",
                bad_out.to_str().unwrap(),
            ],
            "font.ttf",
        ),
        (
            vec![
                "raster",
                svg.to_str().unwrap(),
                "-o",
                bad_out.to_str().unwrap(),
                "--width",
                "1000000",
                "--height",
                "1000000",
            ],
            "pixels",
        ),
        (
            vec![
                "raster",
                svg.to_str().unwrap(),
                "-o",
                bad_out.to_str().unwrap(),
                "--scale",
                "-2",
            ],
            "scale",
        ),
        (
            vec![
                "raster",
                svg.to_str().unwrap(),
                "-o",
                bad_out.to_str().unwrap(),
                "--samples-per-pixel",
                "3",
            ],
            "samples-per-pixel",
        ),
        (
            vec![
                "raster",
                svg.to_str().unwrap(),
                "-o",
                bad_out.to_str().unwrap(),
                "--tolerance",
                "0",
            ],
            "tolerance",
        ),
        (
            vec![
                "raster",
                svg.to_str().unwrap(),
                "-o",
                bad_out.to_str().unwrap(),
                "--background",
                "nocolour",
            ],
            "background",
        ),
        (vec!["raster", svg.to_str().unwrap(), "-o", "x.jpg"], ".png"),
        (
            vec![
                "raster",
                "--font",
                ubuntu.to_str().unwrap(),
                "--text",
                "a",
                "--size",
                "-3",
                "-o",
                bad_out.to_str().unwrap(),
            ],
            "size",
        ),
    ];
    for (args, needle) in cases {
        let out = casteljau(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(needle), "{args:?}: {}", stderr(&out));
    }
    assert!(!bad_out.exists(), "a failed run leaves no file");
}

#[test]
fn validate_soak_runs_chunks_with_consecutive_seeds() {
    if common::gpu("validate_soak_runs_chunks_with_consecutive_seeds").is_none() {
        return;
    }
    let out = casteljau(&[
        "validate",
        "--random",
        "40",
        "--soak",
        "2",
        "--seed",
        "11",
        "--threshold",
        "forward-classic=bound",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}{}", stderr(&out));
    assert!(
        text.contains("chunk 1/2 (seed 11, 40 segments") && text.contains("chunk 2/2 (seed 12"),
        "{text}"
    );
    assert!(
        text.contains("soak: 2 chunks, 80 segments, 0 failed"),
        "{text}"
    );
    // A chunk over a threshold fails the soak.
    let out = casteljau(&[
        "validate",
        "--random",
        "40",
        "--soak",
        "2",
        "--threshold",
        "horner=1e-12",
    ]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let out = casteljau(&["validate", "--soak", "0"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn bench_takes_real_outlines() {
    let svg = tmp("a.svg");
    std::fs::write(
        &svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="200" height="200">
  <path d="M10 100 C 40 10, 160 10, 190 100 Q 100 190 10 100 Z" fill="black"/>
  <circle cx="100" cy="100" r="40" fill="red"/>
</svg>"#,
    )
    .unwrap();
    let arg = format!("embedded,{}", svg.display());
    let v = bench_json(&["--outlines", &arg, "--no-gpu"]);
    let input = v["input"].as_str().unwrap();
    assert!(
        input.contains("embedded font") && input.contains("a.svg"),
        "{input}"
    );
    let rows = v["rows"].as_array().unwrap();
    let adaptive: Vec<&serde_json::Value> =
        rows.iter().filter(|r| r["section"] == "adaptive").collect();
    // Ours on every segment; the peers on the quadratics and cubics they take (a note says so).
    assert!(adaptive.iter().any(|r| r["name"] == "kurbo::flatten"));
    for r in &adaptive {
        let dev = r["worst_deviation_over_tolerance"].as_f64().unwrap();
        let name = r["name"].as_str().unwrap();
        if name.starts_with("casteljau") {
            assert!(dev <= 1.0, "{name}: {dev}");
            assert!(r["lines_vs_greedy"].as_f64().unwrap() <= 1.10, "{r}");
        }
    }
    let notes = v["notes"].to_string();
    assert!(notes.contains("segments they take"), "{notes}");
    std::fs::remove_file(svg).unwrap();
}

#[test]
fn bench_outline_folders_are_searched_once_through_symlinks() {
    // Two links back up the tree: followed naively, 2^40 paths before the kernel refuses one.
    let dir = tmp("outline-folder");
    for sub in ["a", "b"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
        std::os::unix::fs::symlink("..", dir.join(sub).join("up")).unwrap();
    }
    std::fs::write(
        dir.join("a/c.svg"),
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="20" height="20"><circle cx="10" cy="10" r="8"/></svg>"#,
    )
    .unwrap();
    let v = bench_json(&[
        "--outlines",
        dir.to_str().unwrap(),
        "--no-gpu",
        "--sections",
        "adaptive",
    ]);
    let input = v["input"].as_str().unwrap();
    assert!(input.contains("1 SVG files under"), "{input}");
}
