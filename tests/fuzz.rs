//! Property-based fuzzing of the front ends, on the stable toolchain (proptest): the SVG parser
//! and the CPU fill on hostile documents, the font path on corrupted fonts, and the command line
//! on random argument combinations. Each asserts no panic and an answer in bounded time (the
//! command lines also in bounded memory); the budgets are small so the suite stays fast in debug
//! builds.

mod common;

use casteljau::raster::{fit, parse_svg, raster_cpu, text_drawing, RasterOptions};
use proptest::prelude::*;
use std::time::{Duration, Instant};

/// Attribute values that are numbers, near-numbers, or garbage.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        (-1e3f64..1e3).prop_map(|v| format!("{v:.3}")),
        any::<f64>().prop_map(|v| format!("{v:e}")),
        Just("1e39".to_string()),
        Just("-0".to_string()),
        Just("NaN".to_string()),
        Just("".to_string()),
        Just("1px".to_string()),
        Just("50%".to_string()),
    ]
}

/// Path data from random commands with random (sometimes too few) numbers.
fn path_data() -> impl Strategy<Value = String> {
    let command = (
        prop::sample::select(vec![
            "M", "m", "L", "l", "H", "h", "V", "v", "C", "c", "S", "s", "Q", "q", "T", "t", "A",
            "a", "Z", "z", "X",
        ]),
        prop::collection::vec(number(), 0..8),
    )
        .prop_map(|(c, n)| format!("{c}{}", n.join(" ")));
    prop::collection::vec(command, 0..12).prop_map(|v| v.join(" "))
}

fn element() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        path_data().prop_map(|d| format!("<path d=\"{d}\"/>")),
        (number(), number(), number(), number(), number()).prop_map(|(x, y, w, h, r)| format!(
            "<rect x=\"{x}\" y=\"{y}\" width=\"{w}\" height=\"{h}\" rx=\"{r}\"/>"
        )),
        (number(), number(), number()).prop_map(|(x, y, r)| format!(
            "<circle cx=\"{x}\" cy=\"{y}\" r=\"{r}\" fill=\"red\"/>"
        )),
        (number(), number(), number(), number()).prop_map(|(x, y, a, b)| format!(
            "<ellipse cx=\"{x}\" cy=\"{y}\" rx=\"{a}\" ry=\"{b}\"/>"
        )),
        prop::collection::vec(number(), 0..9).prop_map(|p| format!(
            "<polygon points=\"{}\" fill-rule=\"evenodd\"/>",
            p.join(",")
        )),
        Just("<image href=\"x.png\"/>".to_string()),
        Just("<text>hi</text>".to_string()),
    ];
    leaf.prop_recursive(4, 24, 4, |inner| {
        (
            prop::collection::vec(inner, 0..4),
            prop::sample::select(vec![
                "",
                " transform=\"rotate(30) scale(2)\"",
                " transform=\"matrix(1e39 0 0 1 0 0)\"",
                " transform=\"skewX(90)\"",
                " opacity=\"0.5\"",
                " style=\"fill:#0f0;display:none\"",
                " fill=\"url(#missing)\"",
                " transform=\"bogus\"",
                " stroke=\"blue\" stroke-width=\"1e39\"",
                " stroke=\"red\" stroke-dasharray=\"1e-9 1e-9\"",
                " stroke=\"red\" stroke-width=\"3\" stroke-linejoin=\"round\" stroke-linecap=\"square\" stroke-dasharray=\"2,1,0\"",
                " stroke=\"#000\" stroke-miterlimit=\"0.5\" vector-effect=\"non-scaling-stroke\"",
                " stroke=\"green\" stroke-width=\"NaN\" stroke-dashoffset=\"-1e30\" paint-order=\"stroke\"",
            ]),
        )
            .prop_map(|(children, attr)| format!("<g{attr}>{}</g>", children.concat()))
    })
}

fn document() -> impl Strategy<Value = String> {
    (
        prop::collection::vec(element(), 0..5),
        number(),
        number(),
        prop::sample::select(vec!["", " viewBox=\"0 0 50 50\"", " viewBox=\"0 0 0 0\"", " viewBox=\"x\""]),
    )
        .prop_map(|(els, w, h, vb)| {
            format!(
                "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\"{vb}>{}</svg>",
                els.concat()
            )
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, failure_persistence: None, .. ProptestConfig::default() })]

    #[test]
    fn hostile_svg_parses_or_errors_and_fills_in_bounded_time(doc in document()) {
        let start = Instant::now();
        if let Ok(drawing) = parse_svg(&doc, "fuzz.svg") {
            let mut options = RasterOptions::default();
            options.width = 24;
            options.height = 24;
            options.samples_per_pixel = 1;
            if let Ok(fitted) = fit(&drawing, 24, 24) {
                let _ = raster_cpu(&fitted, &options);
            }
        }
        prop_assert!(start.elapsed() < Duration::from_secs(20), "took {:?}: {doc}", start.elapsed());
    }

    #[test]
    fn arbitrary_text_as_svg_never_panics(text in ".{0,300}") {
        let _ = parse_svg(&text, "fuzz.svg");
    }

    #[test]
    fn corrupted_fonts_draw_or_error(flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..64), cut in any::<prop::sample::Index>()) {
        let mut font = epaint_default_fonts::UBUNTU_LIGHT.to_vec();
        for (at, byte) in flips {
            let i = at.index(font.len());
            font[i] = byte;
        }
        if cut.index(4) == 0 {
            font.truncate(cut.index(font.len()));
        }
        let start = Instant::now();
        let _ = text_drawing(&font, "fuzz.ttf", "Hamburgefonstiv 1/2", 24.0);
        prop_assert!(start.elapsed() < Duration::from_secs(10));
    }
}

/// One random command line: a command with the fixed arguments that keep it fast and on the CPU,
/// then random options from the real ones with values good and bad.
fn command_line() -> impl Strategy<Value = Vec<String>> {
    let value = prop::sample::select(vec![
        "0",
        "1",
        "2",
        "-1",
        "3.5",
        "1e9",
        "4294967296",
        "nan",
        "inf",
        "",
        "x",
        "json",
        "1,2",
        "0.25",
        "decasteljau",
        "forward",
        "t,tangent",
        "2,3",
        "#fff",
        "64",
    ]);
    let option = prop::sample::select(vec![
        "--samples",
        "--t",
        "--tolerance",
        "--method",
        "--chunk",
        "--max-vertices",
        "--attributes",
        "--random",
        "--seed",
        "--min-degree",
        "--max-degree",
        "--rational",
        "--dims",
        "--scale",
        "--offset",
        "--gamma",
        "--repeats",
        "--width",
        "--height",
        "--size",
        "--samples-per-pixel",
        "--background",
        "--allow-capped",
    ]);
    let base = prop::sample::select(vec![
        "eval {SEG} --backend cpu -o {OUT}.json",
        "tessellate {SEG} --backend cpu -o {OUT}.csv",
        "tessellate {SEG} --backend cpu -o {OUT}.bin",
        "raster {SVG} --backend cpu -o {OUT}.png",
        "bench --no-gpu --random 20 --repeats 1",
        "bogus",
    ]);
    (base, prop::collection::vec((option, value), 0..4)).prop_map(|(base, opts)| {
        let mut args: Vec<String> = base.split(' ').map(String::from).collect();
        for (o, v) in opts {
            args.push(o.to_string());
            args.push(v.to_string());
        }
        args
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, .. ProptestConfig::default() })]

    #[test]
    fn random_command_lines_exit_cleanly(args in command_line()) {
        let seg = common::tmp("fuzz-segments.json");
        std::fs::write(&seg, r#"{"segments": [{"points": [[0, 0], [1, 2], [3, 0]]}]}"#).unwrap();
        let svg = common::tmp("fuzz.svg");
        std::fs::write(&svg, r#"<svg xmlns="http://www.w3.org/2000/svg" width="20" height="20"><circle cx="10" cy="10" r="8"/></svg>"#).unwrap();
        let out = common::tmp("fuzz-out");
        let args: Vec<String> = args
            .into_iter()
            .map(|a| {
                a.replace("{SEG}", seg.to_str().unwrap())
                    .replace("{SVG}", svg.to_str().unwrap())
                    .replace("{OUT}", out.to_str().unwrap())
            })
            .collect();
        let start = Instant::now();
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let (status, err, peak) = common::casteljau_peak_rss(&argv);
        let code = status.code();
        let err = String::from_utf8_lossy(&err);
        // 0 success, 1 failed checks, 2 bad input (clap's usage errors too); a panic is 101 and
        // a signal has no code.
        prop_assert!(matches!(code, Some(0..=2)), "{args:?} → {code:?}: {err}");
        prop_assert!(!err.contains("panicked"), "{args:?}: {err}");
        prop_assert!(start.elapsed() < Duration::from_secs(60), "{args:?} took {:?}", start.elapsed());
        // Bounded memory: the largest values these options take (2^31 samples, 16384² pixels
        // refused or streamed) stay far below this.
        prop_assert!(peak < 1 << 30, "{args:?} peaked at {peak} bytes");
    }
}
