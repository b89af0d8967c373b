//! Reading segment files and writing results: JSON, CSV, little-endian f32 binary, SVG and PNG,
//! every file written through [`crate::atomic`].

use casteljau::{
    points_from_coords, BezierCurve, Error, GammaCubic, RationalBezier, Result, Segment,
};
use serde::Deserialize;
use std::path::Path;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileIn {
    /// Each segment is converted as soon as it is read, so that the parsed form of the whole
    /// file (a `Vec` per control point) is never held beside the segments.
    #[serde(deserialize_with = "segments_as_read")]
    segments: Vec<Result<Segment>>,
}

/// The `segments` array, converted element by element ([`segment_from`]).
fn segments_as_read<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Vec<Result<Segment>>, D::Error> {
    struct Each;
    impl<'de> serde::de::Visitor<'de> for Each {
        type Value = Vec<Result<Segment>>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a sequence")
        }
        fn visit_seq<A: serde::de::SeqAccess<'de>>(
            self,
            mut seq: A,
        ) -> std::result::Result<Self::Value, A::Error> {
            let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(1 << 16));
            while let Some(s) = seq.next_element::<SegIn>()? {
                out.push(segment_from(s));
            }
            Ok(out)
        }
    }
    d.deserialize_seq(Each)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SegIn {
    points: Vec<Vec<f64>>,
    weights: Option<Vec<f64>>,
    interval: Option<[f64; 2]>,
    gamma: Option<[f64; 2]>,
}

/// Parse a segments document `{"segments": [{"points": [[x, y], …], "weights"?: […],
/// "interval"?: [t0, t1], "gamma"?: [γ1, γ2]}, …]}`. `path` names the source in errors: syntax
/// errors give line and column, bad segments their index and what is wrong.
pub(crate) fn parse_segments(text: &str, path: &str) -> Result<Vec<Segment>> {
    let file: FileIn = serde_json::from_str(text).map_err(|e| Error::Parse {
        path: path.to_string(),
        line: e.line(),
        column: e.column(),
        reason: json_reason(text, &e),
    })?;
    file.segments
        .into_iter()
        .enumerate()
        .map(|(i, s)| s.map_err(|e| e.in_segment(i)))
        .collect()
}

/// serde's message in the words of the file format: the member it concerns (the last key before
/// the error), JSON's names for types, and no second copy of the position (the error has it).
fn json_reason(text: &str, e: &serde_json::Error) -> String {
    let mut msg = e.to_string();
    if let Some(at) = msg.rfind(" at line ") {
        msg.truncate(at);
    }
    for (from, to) in [
        ("invalid type: map", "found an object"),
        ("invalid type: sequence", "found a list"),
        ("invalid type: integer", "found the number"),
        ("invalid type: floating point", "found the number"),
        ("invalid type: string", "found the string"),
        ("invalid type: boolean", "found"),
        ("invalid type: null", "found null"),
        ("expected a sequence", "expected a list [...]"),
        ("expected f64", "expected a number"),
        (
            "expected a tuple of size 2",
            "expected a list of two numbers [a, b]",
        ),
        (
            "expected struct FileIn",
            "expected an object {\"segments\": [...]}",
        ),
        (
            "expected struct SegIn",
            "expected a segment object {\"points\": [...], ...}",
        ),
        (
            "number out of range",
            "a number beyond f64's range (±1.8e308)",
        ),
    ] {
        msg = msg.replace(from, to);
    }
    msg = msg.replace('`', "");
    // The member being read: the last "key": before the error's position.
    let offset = text
        .split_inclusive('\n')
        .take(e.line().saturating_sub(1))
        .map(str::len)
        .sum::<usize>()
        + e.column();
    let before = text.get(..offset.min(text.len())).unwrap_or(text);
    let key = before.rmatch_indices("\":").find_map(|(end, _)| {
        let start = before[..end].rfind('"')? + 1;
        let k = &before[start..end];
        (!k.is_empty() && k.len() <= 32 && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'))
            .then_some(k)
    });
    let data = e.classify() == serde_json::error::Category::Data || msg.contains("beyond f64");
    match key {
        Some(k)
            if data && !msg.starts_with("unknown field") && !msg.starts_with("missing field") =>
        {
            format!("in \"{k}\": {msg}")
        }
        _ => msg,
    }
}

fn segment_from(s: SegIn) -> Result<Segment> {
    let (points, dim) = points_from_coords(&s.points)?;
    let (t0, t1) = s.interval.map_or((0.0, 1.0), |[a, b]| (a, b));
    if let Some([g1, g2]) = s.gamma {
        if points.len() != 4 {
            return Err(Error::InvalidArgument {
                name: "gamma",
                reason: format!(
                    "shape parameters apply to cubics (4 points), this segment has {}",
                    points.len()
                ),
            });
        }
        if s.weights.is_some() {
            return Err(Error::InvalidArgument {
                name: "gamma",
                reason: "a γ-cubic is polynomial: give gamma or weights, not both".into(),
            });
        }
        let g = GammaCubic::new([points[0], points[1], points[2], points[3]], g1, g2, dim)?;
        let c = g.to_bezier()?;
        return Ok(Segment::Polynomial(c.with_interval(t0, t1)?));
    }
    Ok(match s.weights {
        Some(w) => Segment::Rational(RationalBezier::with_interval_from(points, w, dim, t0, t1)?),
        None => Segment::Polynomial(BezierCurve::with_interval_from(points, dim, t0, t1)?),
    })
}

/// Largest input file read (segments, SVG, fonts): larger ones are refused before reading.
pub(crate) const MAX_INPUT_BYTES: u64 = 1 << 30;

/// Read a whole input file (`-`: standard input), refusing more than [`MAX_INPUT_BYTES`] —
/// also from devices and pipes that never end (`/dev/zero`).
pub(crate) fn read_input(path: &Path) -> Result<Vec<u8>> {
    use std::io::Read;
    let too_big = || {
        io_error(
            path,
            format!("larger than the {} MiB input limit", MAX_INPUT_BYTES >> 20),
        )
    };
    let mut bytes = Vec::new();
    let read = if path == Path::new("-") {
        std::io::stdin()
            .lock()
            .take(MAX_INPUT_BYTES + 1)
            .read_to_end(&mut bytes)
    } else {
        let f = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
        if f.metadata()
            .is_ok_and(|m| m.is_file() && m.len() > MAX_INPUT_BYTES)
        {
            return Err(too_big());
        }
        f.take(MAX_INPUT_BYTES + 1).read_to_end(&mut bytes)
    };
    read.map_err(|e| io_error(path, e))?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(too_big());
    }
    Ok(bytes)
}

/// Read and parse a segments file (`-`: standard input); a UTF-8 byte-order mark is skipped.
pub(crate) fn read_segments(path: &Path) -> Result<Vec<Segment>> {
    let bytes = read_input(path)?;
    let name = if path == Path::new("-") {
        "<stdin>".to_string()
    } else {
        path.display().to_string()
    };
    let text =
        std::str::from_utf8(&bytes).map_err(|e| io_error(path, format!("not UTF-8 text: {e}")))?;
    parse_segments(text.strip_prefix('\u{feff}').unwrap_or(text), &name)
}

/// An I/O error naming the file.
pub(crate) fn io_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

pub(crate) use crate::atomic::{write_atomic, write_atomic_with};

/// Encode an image as PNG bytes.
pub(crate) fn png_bytes(img: &image::RgbaImage) -> Result<Vec<u8>> {
    casteljau::raster::encode_png(img)
}

#[cfg(test)]
mod fuzz {
    //! Property-based fuzzing of the segments reader: any text, and structured documents with
    //! hostile values, give segments or an error naming the place — never a panic.
    use super::parse_segments;
    use proptest::prelude::*;

    /// A JSON number, or something in its place that is not one.
    fn value() -> impl Strategy<Value = String> {
        prop_oneof![
            any::<f64>().prop_map(|v| format!("{v:e}")),
            (-1e3f64..1e3).prop_map(|v| v.to_string()),
            Just("1e400".to_string()),
            Just("-1e-400".to_string()),
            Just("null".to_string()),
            Just("\"1\"".to_string()),
            Just("[]".to_string()),
            Just("{}".to_string()),
            Just("9".repeat(300)),
        ]
    }

    fn array(items: impl Strategy<Value = String>, max: usize) -> impl Strategy<Value = String> {
        prop::collection::vec(items, 0..max).prop_map(|v| format!("[{}]", v.join(",")))
    }

    fn segment() -> impl Strategy<Value = String> {
        (
            array(array(value(), 5), 34),
            prop::option::of(array(value(), 34)),
            prop::option::of(array(value(), 3)),
            prop::option::of(array(value(), 3)),
        )
            .prop_map(|(points, weights, interval, gamma)| {
                let mut s = format!("{{\"points\":{points}");
                for (k, v) in [
                    ("weights", weights),
                    ("interval", interval),
                    ("gamma", gamma),
                ] {
                    if let Some(v) = v {
                        s.push_str(&format!(",\"{k}\":{v}"));
                    }
                }
                s + "}"
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, .. ProptestConfig::default() })]

        #[test]
        fn any_text_is_segments_or_an_error(text in ".{0,400}") {
            let _ = parse_segments(&text, "fuzz.json");
        }

        #[test]
        fn hostile_segment_documents_never_panic(segs in prop::collection::vec(segment(), 0..6)) {
            let doc = format!("{{\"segments\":[{}]}}", segs.join(","));
            match parse_segments(&doc, "fuzz.json") {
                Ok(s) => prop_assert_eq!(s.len(), segs.len()),
                Err(e) => {
                    let m = e.to_string();
                    prop_assert!(m.contains("fuzz.json") || m.starts_with("segment "), "{}", m);
                    prop_assert!(m.len() < 600, "message of {} bytes", m.len());
                }
            }
        }
    }
}
