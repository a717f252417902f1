//! Fuzzing on stable, inside `cargo test`: seeded random byte and structure
//! mutations of URDF texts, and random DH tables and screw axes, fed to the
//! model constructors. The only assertion is that every call returns `Ok` or
//! `Err`: no panic, no abort, no hang.
//!
//! Inputs: every file of `python/tests/hostile/corpus/` (and its `crashes/`)
//! as it is, then `DIFFIK_FUZZ_CASES` (default 300) mutations per suite of
//! those files and of the real Panda, UR5 and iiwa URDFs when installed,
//! seeded by `DIFFIK_TEST_SEED`. Case `i` depends only on the seed and `i`.
//!
//! Each suite runs its cases in a worker: this test binary run again, under
//! `ulimit -v` (2 GiB), printing a line before and after each case. A case
//! that panics (caught with `catch_unwind`), kills the worker (stack
//! overflow, failed allocation) or takes longer than 10 s is written to
//! `corpus/crashes/` and named in the failure; the worker then resumes after
//! it. Crash files replay first on every later run.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::collections::hash_map::DefaultHasher;
use std::fmt::Write as _;
use std::hash::{Hash, Hasher};
use std::io::{BufRead, BufReader};
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::sync::Mutex;
use std::time::Duration;

use common::{random_q, Rng};
use diffik::{DhConvention, DhRow, JointKind, Model, Reference, ScrewAxis, UrdfOptions, SE3};
use nalgebra::Matrix4;

/// Set in a worker: the index of the first case to run.
const WORKER: &str = "DIFFIK_FUZZ_WORKER";
/// A case that runs longer than this is a hang.
const CASE_TIMEOUT: Duration = Duration::from_secs(10);
/// Address-space limit of a worker, KiB.
const WORKER_MEMORY_KIB: u64 = 2 << 20;
/// A run stops after this many failing cases.
const MAX_FAILURES: usize = 10;

fn fuzz_cases() -> usize {
    std::env::var("DIFFIK_FUZZ_CASES").ok().and_then(|s| s.trim().parse().ok()).unwrap_or(300)
}

fn seed() -> u64 {
    std::env::var("DIFFIK_TEST_SEED").ok().and_then(|s| s.trim().parse().ok()).unwrap_or(0)
}

fn corpus_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../python/tests/hostile/corpus");
    std::fs::canonicalize(&dir).unwrap_or(dir)
}

// ---------------------------------------------------------------------------
// Cases

#[derive(Debug, Clone)]
enum Case {
    Urdf { text: String, base: Option<String>, tip: Option<String> },
    Dh { rows: Vec<DhRow>, convention: DhConvention, tool: Option<[f64; 16]> },
    Screws { home: [f64; 16], screws: Vec<[f64; 6]>, body: bool },
}

/// Runs one case; `Ok` and `Err` are both fine. A loaded model is exercised
/// too: forward kinematics, Jacobians and random configurations. True when
/// a model loaded.
fn run_case(case: &Case) -> bool {
    let model = match case {
        Case::Urdf { text, base, tip } => {
            Model::from_urdf_str(text, &UrdfOptions { base: base.clone(), tip: tip.clone() })
        }
        Case::Dh { rows, convention, tool } => {
            Model::from_dh("fuzz", rows, *convention, tool.map(|t| SE3::from_matrix(&Matrix4::from_row_slice(&t))))
        }
        Case::Screws { home, screws, body } => {
            let home = SE3::from_matrix(&Matrix4::from_row_slice(home));
            let screws: Vec<ScrewAxis> = screws.iter().map(|s| ScrewAxis::from_array(*s)).collect();
            if *body {
                Model::from_body_screws("fuzz", home, &screws)
            } else {
                Model::from_space_screws("fuzz", home, &screws)
            }
        }
    };
    match model {
        Ok(model) => {
            exercise(&model);
            true
        }
        Err(_) => false,
    }
}

fn exercise(model: &Model) {
    let mut data = model.data();
    let mut rng = Rng::new(7);
    let mut configurations = vec![model.neutral()];
    configurations.extend((0..3).map(|_| random_q(model, &mut rng)));
    for q in &configurations {
        let _ = model.within_limits(q);
        let _ = model.fk(&mut data, q);
        for reference in [Reference::World, Reference::Body, Reference::Space] {
            let _ = model.jacobian(&mut data, q, reference).map(|j| j.ncols());
        }
        for frame in model.frames().iter().map(|f| f.name.clone()).collect::<Vec<_>>() {
            if let Ok(id) = model.frame_id(&frame) {
                let _ = model.fk_frame(&mut data, q, id);
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Hostile values

const NUMBERS: &[&str] = &[
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e309",
    "1.7976931348623157e308",
    "5e-324",
    "1e-310",
    "-0",
    "0",
    "1",
    "-1",
    "1e300 1e300 0",
    "0 0 0",
    "1 2",
    "1 2 3 4",
    "nan nan nan",
    "inf 0 0",
    "1e308 1e308 1e308",
    "3.14159265358979323846264338327950288419716939937510",
    "00000000000000000000000000000000000000000000000001",
    "18446744073709551617",
    "0x10",
    "1_000",
    "+-1",
    "1e",
    ".",
    "-",
    "1,5",
];

const STRINGS: &[&str] = &[
    "",
    " ",
    "\t\n",
    "a b",
    "&amp;",
    "&lt;&gt;",
    "&#0;",
    "&#x10FFFF;",
    "&undefined;",
    "]]>",
    "<",
    "\"",
    "'",
    "é",
    "\u{202e}",
    "\u{feff}",
    "REVOLUTE",
    "revolute ",
    "floating",
    "planar",
    "spherical",
    "screw",
    "unknown",
];

const TYPES: &[&str] =
    &["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical", "screw", "", "Revolute"];

fn hostile_value(rng: &mut Rng) -> String {
    match rng.next_u64() % 4 {
        0 | 1 => pick(rng, NUMBERS).to_string(),
        2 => pick(rng, STRINGS).to_string(),
        _ => {
            let n = [1usize, 10, 1000, 100_000][(rng.next_u64() % 4) as usize];
            "9".repeat(n)
        }
    }
}

fn hostile_f64(rng: &mut Rng) -> f64 {
    const SPECIAL: &[f64] = &[
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::MAX,
        f64::MIN,
        f64::MIN_POSITIVE,
        5e-324,
        1e-310,
        -0.0,
        0.0,
        1e300,
        -1e300,
        1e154,
        1.0,
        -1.0,
        std::f64::consts::PI,
    ];
    match rng.next_u64() % 3 {
        0 => SPECIAL[(rng.next_u64() % SPECIAL.len() as u64) as usize],
        1 => rng.uniform(-2.0, 2.0),
        _ => f64::from_bits(rng.next_u64()),
    }
}

fn pick<'a>(rng: &mut Rng, items: &'a [&'a str]) -> &'a str {
    items[(rng.next_u64() % items.len() as u64) as usize]
}

fn below(rng: &mut Rng, n: usize) -> usize {
    if n == 0 {
        0
    } else {
        (rng.next_u64() % n as u64) as usize
    }
}

// ---------------------------------------------------------------------------
// URDF mutations

/// Byte spans `[start, end)` of the elements `<tag ...>...</tag>` or `<tag .../>`.
fn elements(text: &str, tag: &str) -> Vec<(usize, usize)> {
    let open = format!("<{tag}");
    let close = format!("</{tag}>");
    let mut spans = Vec::new();
    let mut from = 0;
    while let Some(pos) = text[from..].find(&open) {
        let start = from + pos;
        let after = start + open.len();
        from = after;
        if !text[after..].starts_with([' ', '>', '/', '\n', '\t']) {
            continue;
        }
        let Some(gt) = text[after..].find('>') else { break };
        let head_end = after + gt + 1;
        let end = if text[..head_end].ends_with("/>") {
            head_end
        } else {
            match text[head_end..].find(&close) {
                Some(c) => head_end + c + close.len(),
                None => continue,
            }
        };
        spans.push((start, end));
    }
    spans
}

/// Byte spans of the values of `name="..."` attributes (any name when `None`).
fn attribute_values(text: &str, name: Option<&str>) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let bytes = text.as_bytes();
    let mut i = 0;
    while let Some(pos) = text[i..].find("=\"") {
        let eq = i + pos;
        let start = eq + 2;
        let Some(len) = text[start..].find('"') else { break };
        let matches = match name {
            None => true,
            Some(n) => {
                let mut k = eq;
                while k > 0 && (bytes[k - 1].is_ascii_alphanumeric() || bytes[k - 1] == b'_') {
                    k -= 1;
                }
                &text[k..eq] == n
            }
        };
        if matches {
            spans.push((start, start + len));
        }
        i = start + len + 1;
    }
    spans
}

fn link_names(text: &str) -> Vec<String> {
    let mut names = Vec::new();
    for (s, e) in elements(text, "link") {
        if let Some(&(vs, ve)) = attribute_values(&text[s..e], Some("name")).first() {
            names.push(text[s + vs..s + ve].to_string());
        }
    }
    names
}

fn replace_span(text: &str, (s, e): (usize, usize), with: &str) -> String {
    let mut out = String::with_capacity(text.len() + with.len());
    out.push_str(&text[..s]);
    out.push_str(with);
    out.push_str(&text[e..]);
    out
}

/// A char boundary at or below `i`.
fn boundary(text: &str, mut i: usize) -> usize {
    i = i.min(text.len());
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn any_element(rng: &mut Rng, text: &str) -> Option<(usize, usize)> {
    let tags = ["joint", "link", "origin", "axis", "limit", "parent", "child", "mimic", "visual", "inertial"];
    let tag = tags[below(rng, tags.len())];
    let spans = elements(text, tag);
    if spans.is_empty() {
        None
    } else {
        Some(spans[below(rng, spans.len())])
    }
}

fn mutate(rng: &mut Rng, text: &str) -> String {
    let t = text;
    if rng.next_u64() % 4 == 0 {
        // one number replaced by an extreme one: the document stays well-formed and often loads
        const FLOATS: &[&str] = &[
            "1e308", "-1e308", "1e300", "5e-324", "1e-310", "-0", "0", "1e154", "-1e154", "nan", "inf", "3e-8", "1e6",
        ];
        let spans = numbers(t);
        if !spans.is_empty() {
            return replace_span(t, spans[below(rng, spans.len())], pick(rng, FLOATS));
        }
    }
    match rng.next_u64() % 16 {
        // delete an element
        0 => any_element(rng, t).map(|s| replace_span(t, s, "")),
        // duplicate an element, sometimes many times
        1 => any_element(rng, t).map(|(s, e)| {
            let times = [1usize, 2, 50][below(rng, 3)];
            replace_span(t, (s, e), &t[s..e].repeat(times + 1))
        }),
        // swap two elements
        2 => {
            let spans = elements(t, if rng.next_u64() % 2 == 0 { "joint" } else { "link" });
            (spans.len() >= 2).then(|| {
                let (a, b) = (below(rng, spans.len()), below(rng, spans.len()));
                let (first, second) = (spans[a.min(b)], spans[a.max(b)]);
                if first == second || first.1 > second.0 {
                    return t.to_string();
                }
                format!(
                    "{}{}{}{}{}",
                    &t[..first.0],
                    &t[second.0..second.1],
                    &t[first.1..second.0],
                    &t[first.0..first.1],
                    &t[second.1..]
                )
            })
        }
        // a hostile attribute value
        3..=5 => {
            let spans = attribute_values(t, None);
            (!spans.is_empty()).then(|| replace_span(t, spans[below(rng, spans.len())], &hostile_value(rng)))
        }
        // rename a link (its references break, or it collides with another name)
        6 => {
            let names = link_names(t);
            (!names.is_empty()).then(|| {
                let old = &names[below(rng, names.len())];
                let new =
                    if rng.next_u64() % 2 == 0 { names[below(rng, names.len())].clone() } else { hostile_value(rng) };
                let target = format!("name=\"{old}\"");
                let spans: Vec<usize> = t.match_indices(&target).map(|(i, _)| i).collect();
                if spans.is_empty() {
                    return t.to_string();
                }
                let at = spans[below(rng, spans.len())];
                replace_span(t, (at, at + target.len()), &format!("name=\"{new}\""))
            })
        }
        // reparent a joint: another link as its parent or child (cycles, forests)
        7 => {
            let names = link_names(t);
            let spans: Vec<(usize, usize)> = elements(t, "parent").into_iter().chain(elements(t, "child")).collect();
            (!names.is_empty() && !spans.is_empty()).then(|| {
                let new = &names[below(rng, names.len())];
                replace_span(t, spans[below(rng, spans.len())], &format!("<parent link=\"{new}\"/>"))
            })
        }
        // another joint type
        8 => {
            let spans = attribute_values(t, Some("type"));
            (!spans.is_empty()).then(|| replace_span(t, spans[below(rng, spans.len())], pick(rng, TYPES)))
        }
        // truncate
        9 => Some(t[..boundary(t, below(rng, t.len() + 1))].to_string()),
        // deep nesting, closed or not
        10 => {
            let depth = [10usize, 100, 1000, 20_000][below(rng, 4)];
            let at = boundary(t, below(rng, t.len() + 1));
            let close = if rng.next_u64() % 2 == 0 { "</x>".repeat(depth) } else { String::new() };
            Some(format!("{}{}{}{}", &t[..at], "<x>".repeat(depth), close, &t[at..]))
        }
        // an internal entity and many references to it
        11 => {
            let size = [1usize, 100, 10_000][below(rng, 3)];
            let refs = [1usize, 100, 10_000][below(rng, 3)];
            let body = t.trim_start_matches(|c| c != '<').to_string();
            let body =
                body.strip_prefix("<?xml").map_or(body.clone(), |r| r[r.find("?>").map_or(0, |p| p + 2)..].to_string());
            let at = body.find("<link").unwrap_or(0);
            Some(format!(
                "<!DOCTYPE robot [<!ENTITY e \"{}\">]>{}{}{}",
                "x".repeat(size),
                &body[..at],
                "&e;".repeat(refs),
                &body[at..]
            ))
        }
        // random bytes in the text (XML-significant ones mostly)
        12 => {
            let mut bytes = t.as_bytes().to_vec();
            for _ in 0..1 + below(rng, 8) {
                let at = below(rng, bytes.len() + 1);
                let alphabet = b"<>/=\"'&;!?[]- \n\x00\xff\xc3x9.e";
                let b = alphabet[below(rng, alphabet.len())];
                match rng.next_u64() % 3 {
                    0 if at < bytes.len() => bytes[at] = b,
                    1 if at < bytes.len() => {
                        bytes.remove(at);
                    }
                    _ => bytes.insert(at, b),
                }
            }
            Some(String::from_utf8_lossy(&bytes).into_owned())
        }
        // delete or duplicate a byte range
        13 => {
            let a = boundary(t, below(rng, t.len() + 1));
            let b = boundary(t, a + below(rng, 200));
            Some(if rng.next_u64() % 2 == 0 {
                format!("{}{}", &t[..a], &t[b..])
            } else {
                format!("{}{}{}", &t[..b], &t[a..b], &t[b..])
            })
        }
        // a mimic element with hostile numbers in a joint
        14 => elements(t, "joint").first().map(|&(s, e)| {
            let mimic = format!(
                "<mimic joint=\"{}\" multiplier=\"{}\" offset=\"{}\"/>",
                hostile_value(rng),
                pick(rng, NUMBERS),
                pick(rng, NUMBERS)
            );
            let at = t[s..e].rfind("</joint>").map_or(e, |p| s + p);
            format!("{}{}{}", &t[..at], mimic, &t[at..])
        }),
        // another root element
        _ => Some(t.replacen("<robot", "<model", 1).replacen("</robot>", "</model>", 1)),
    }
    .unwrap_or_else(|| t.to_string())
}

/// `None` (the root, the single leaf) with probability `none`, else mostly a
/// link of the document, sometimes a hostile name.
fn chain_option(rng: &mut Rng, names: &[String], none: f64) -> Option<String> {
    let r = rng.unit();
    if r < none {
        None
    } else if r < 0.9 && !names.is_empty() {
        Some(names[below(rng, names.len())].clone())
    } else {
        Some(hostile_value(rng))
    }
}

/// Byte spans of the numbers inside attribute values.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    for (vs, ve) in attribute_values(text, None) {
        let value = &text[vs..ve];
        let mut offset = 0;
        for word in value.split(' ') {
            if !word.is_empty() && word.parse::<f64>().is_ok() {
                spans.push((vs + offset, vs + offset + word.len()));
            }
            offset += word.len() + 1;
        }
    }
    spans
}

// ---------------------------------------------------------------------------
// Tables

/// Each number of a table case is hostile (`hostile_f64`) with probability `p`.
struct Table<'a> {
    rng: &'a mut Rng,
    p: f64,
}

impl Table<'_> {
    fn spoil(&mut self, v: f64) -> f64 {
        if self.rng.unit() < self.p {
            hostile_f64(self.rng)
        } else {
            v
        }
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let v = self.rng.uniform(lo, hi);
        self.spoil(v)
    }

    /// A rigid pose, mostly; sometimes one with a hostile entry or all hostile entries.
    fn pose(&mut self) -> [f64; 16] {
        let mut m = [0.0; 16];
        let xyz = [self.uniform(-1.0, 1.0), self.uniform(-1.0, 1.0), self.uniform(-1.0, 1.0)];
        let rpy = [self.uniform(-3.0, 3.0), self.uniform(-3.0, 3.0), self.uniform(-3.0, 3.0)];
        SE3::from_xyz_rpy(xyz, rpy).write_row_major(&mut m);
        match self.rng.next_u64() % 8 {
            0 => {
                let i = below(self.rng, 16);
                m[i] = hostile_f64(self.rng);
            }
            1 => m.iter_mut().for_each(|v| *v = hostile_f64(self.rng)),
            _ => {}
        }
        m
    }

    /// A DH row's kind: helical (which DH tables cannot hold) only in hostile cases.
    fn kind(&mut self) -> JointKind {
        match self.rng.next_u64() % 4 {
            0 => JointKind::Prismatic,
            1 => JointKind::Continuous,
            _ if self.rng.unit() < self.p => JointKind::Helical { pitch: self.uniform(-0.1, 0.1) },
            _ => JointKind::Revolute,
        }
    }

    /// A screw axis: a unit omega and v = -omega x point + pitch omega, or omega = 0 and a unit v.
    fn screw(&mut self) -> [f64; 6] {
        let u = self.rng.unit_vector3();
        let s = if self.rng.next_u64() % 4 == 0 {
            [0.0, 0.0, 0.0, u.x, u.y, u.z]
        } else {
            let point = self.rng.vector3(-1.0, 1.0);
            let v = -u.cross(&point) + u * self.rng.uniform(-0.1, 0.1);
            [u.x, u.y, u.z, v.x, v.y, v.z]
        };
        s.map(|x| self.spoil(x))
    }
}

fn table_case(rng: &mut Rng) -> Case {
    let n = [0usize, 1, 2, 6, 7, 30][below(rng, 6)];
    let p = [0.0, 0.0, 0.02, 0.3][below(rng, 4)];
    let screws = rng.next_u64() % 3 == 0;
    let body = rng.next_u64() % 2 == 0;
    let mut t = Table { rng, p };
    if screws {
        let screws = (0..n).map(|_| t.screw()).collect();
        return Case::Screws { home: t.pose(), screws, body };
    }
    let pi = std::f64::consts::PI;
    let rows = (0..n)
        .map(|_| {
            let r = t.rng.unit();
            let (lower, upper) = if r < t.p {
                (hostile_f64(t.rng), hostile_f64(t.rng))
            } else if r < 2.0 * t.p {
                (1.0, 1.0)
            } else {
                (-pi, pi)
            };
            DhRow {
                kind: t.kind(),
                a: t.uniform(-1.0, 1.0),
                alpha: t.uniform(-pi, pi),
                d: t.uniform(-1.0, 1.0),
                theta: t.uniform(-pi, pi),
                lower,
                upper,
            }
        })
        .collect();
    let convention = if t.rng.next_u64() % 2 == 0 { DhConvention::Standard } else { DhConvention::Modified };
    let tool = (t.rng.next_u64() % 2 == 0).then(|| t.pose());
    Case::Dh { rows, convention, tool }
}

// ---------------------------------------------------------------------------
// Corpus files and crash files
//
// A URDF crash file may start with `<!-- diffik-fuzz base=B tip=T -->`, B and T
// `none` or `hex:` and the name's UTF-8 bytes in hex. A table crash file
// (`.dh`, `.screws`) holds one line per field, values as Rust prints them.

fn hex(s: &Option<String>) -> String {
    match s {
        None => "none".into(),
        Some(s) => format!("hex:{}", s.bytes().map(|b| format!("{b:02x}")).collect::<String>()),
    }
}

fn unhex(s: &str) -> Option<String> {
    let h = s.strip_prefix("hex:")?;
    let bytes: Vec<u8> =
        (0..h.len() / 2).filter_map(|i| u8::from_str_radix(h.get(2 * i..2 * i + 2)?, 16).ok()).collect();
    Some(String::from_utf8_lossy(&bytes).into_owned())
}

fn floats(words: &[&str]) -> Vec<f64> {
    words.iter().map(|w| w.parse::<f64>().unwrap_or(f64::NAN)).collect()
}

fn encode(case: &Case) -> (String, &'static str) {
    match case {
        Case::Urdf { text, base, tip } => {
            let header = if base.is_some() || tip.is_some() {
                format!("<!-- diffik-fuzz base={} tip={} -->\n", hex(base), hex(tip))
            } else {
                String::new()
            };
            (format!("{header}{text}"), "urdf")
        }
        Case::Dh { rows, convention, tool } => {
            let mut s =
                format!("convention {}\n", if *convention == DhConvention::Standard { "standard" } else { "modified" });
            if let Some(t) = tool {
                let _ = writeln!(s, "tool {}", t.iter().map(|v| format!("{v:?}")).collect::<Vec<_>>().join(" "));
            }
            for r in rows {
                let kind = match r.kind {
                    JointKind::Helical { pitch } => format!("helical:{pitch:?}"),
                    k => k.name().to_string(),
                };
                let _ = writeln!(
                    s,
                    "row {kind} {:?} {:?} {:?} {:?} {:?} {:?}",
                    r.a, r.alpha, r.d, r.theta, r.lower, r.upper
                );
            }
            (s, "dh")
        }
        Case::Screws { home, screws, body } => {
            let mut s =
                format!("body {body}\nhome {}\n", home.iter().map(|v| format!("{v:?}")).collect::<Vec<_>>().join(" "));
            for sc in screws {
                let _ = writeln!(s, "screw {}", sc.iter().map(|v| format!("{v:?}")).collect::<Vec<_>>().join(" "));
            }
            (s, "screws")
        }
    }
}

fn decode(path: &Path) -> Option<Case> {
    let bytes = std::fs::read(path).ok()?;
    let text = String::from_utf8_lossy(&bytes).into_owned();
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    match ext {
        "dh" => {
            let (mut rows, mut convention, mut tool) = (Vec::new(), DhConvention::Standard, None);
            for line in text.lines() {
                let w: Vec<&str> = line.split_whitespace().collect();
                match w.as_slice() {
                    ["convention", "modified"] => convention = DhConvention::Modified,
                    ["tool", rest @ ..] if rest.len() == 16 => tool = floats(rest).try_into().ok(),
                    ["row", kind, rest @ ..] if rest.len() == 6 => {
                        let v = floats(rest);
                        let kind = match *kind {
                            "prismatic" => JointKind::Prismatic,
                            "continuous" => JointKind::Continuous,
                            k if k.starts_with("helical:") => {
                                JointKind::Helical { pitch: k[8..].parse().unwrap_or(f64::NAN) }
                            }
                            _ => JointKind::Revolute,
                        };
                        rows.push(DhRow { kind, a: v[0], alpha: v[1], d: v[2], theta: v[3], lower: v[4], upper: v[5] });
                    }
                    _ => {}
                }
            }
            Some(Case::Dh { rows, convention, tool })
        }
        "screws" => {
            let (mut home, mut screws, mut body) = ([0.0; 16], Vec::new(), false);
            for line in text.lines() {
                let w: Vec<&str> = line.split_whitespace().collect();
                match w.as_slice() {
                    ["body", b] => body = *b == "true",
                    ["home", rest @ ..] if rest.len() == 16 => home = floats(rest).try_into().ok()?,
                    ["screw", rest @ ..] if rest.len() == 6 => screws.push(floats(rest).try_into().ok()?),
                    _ => {}
                }
            }
            Some(Case::Screws { home, screws, body })
        }
        "urdf" | "xml" => {
            let (mut base, mut tip) = (None, None);
            if let Some(rest) = text.strip_prefix("<!-- diffik-fuzz ") {
                for word in rest.lines().next().unwrap_or("").split_whitespace() {
                    if let Some(v) = word.strip_prefix("base=") {
                        base = unhex(v);
                    } else if let Some(v) = word.strip_prefix("tip=") {
                        tip = unhex(v);
                    }
                }
            }
            Some(Case::Urdf { text, base, tip })
        }
        _ => None,
    }
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| rd.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_file()).collect())
        .unwrap_or_default();
    files.sort();
    files
}

/// The corpus and crash files of one suite, as cases.
fn corpus_cases(urdf: bool) -> Vec<(PathBuf, Case)> {
    let dir = corpus_dir();
    files_in(&dir)
        .into_iter()
        .chain(files_in(&dir.join("crashes")))
        .filter_map(|p| decode(&p).map(|c| (p, c)))
        .filter(|(_, c)| matches!(c, Case::Urdf { .. }) == urdf)
        .collect()
}

/// The real robot descriptions, when installed: `DIFFIK_ROBOT_DATA`, then Python's site-packages.
fn reference_urdfs() -> Vec<String> {
    let mut roots: Vec<PathBuf> =
        std::env::var_os("DIFFIK_ROBOT_DATA").map(|v| std::env::split_paths(&v).collect()).unwrap_or_default();
    let script = "import site; print('\\n'.join(site.getsitepackages() + [site.getusersitepackages()]))";
    if let Ok(out) = Command::new("python3").args(["-c", script]).output() {
        roots.extend(String::from_utf8_lossy(&out.stdout).lines().map(PathBuf::from));
    }
    let relative = [
        "cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf",
        "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf",
        "pybullet_data/kuka_iiwa/model.urdf",
    ];
    relative
        .iter()
        .filter_map(|rel| roots.iter().map(|r| r.join(rel)).find(|p| p.is_file()))
        .filter_map(|p| std::fs::read_to_string(p).ok())
        .collect()
}

// ---------------------------------------------------------------------------
// Suites: case i of a suite, from the corpus then from the generator

struct Suite {
    name: &'static str,
    corpus: Vec<(PathBuf, Case)>,
    /// Texts to mutate: the corpus files (not the crash files) and the real robots.
    seeds: Vec<String>,
    /// The seeds that load as they are; three cases in four start from one of them.
    valid: Vec<String>,
    generated: usize,
}

/// Corpus files that describe a loadable chain (the others are refused as they are).
const VALID_SEEDS: &[&str] = &["minimal.urdf", "all_joint_types.urdf", "two_arms.urdf"];

impl Suite {
    fn new(name: &'static str) -> Self {
        let urdf = name == "urdf";
        let corpus = corpus_cases(urdf);
        let (mut seeds, mut valid) = (Vec::new(), Vec::new());
        if urdf {
            for (path, case) in &corpus {
                let top_level = path.parent() == Some(corpus_dir().as_path());
                if let Case::Urdf { text, .. } = case {
                    if top_level && text.len() < 400_000 {
                        seeds.push(text.clone());
                        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
                        if VALID_SEEDS.contains(&name) {
                            valid.push(text.clone());
                        }
                    }
                }
            }
            valid.extend(reference_urdfs());
            seeds.extend(valid.iter().cloned());
        }
        Self { name, corpus, seeds, valid, generated: fuzz_cases() }
    }

    fn len(&self) -> usize {
        self.corpus.len() + self.generated
    }

    fn case(&self, i: usize) -> Case {
        if let Some((_, c)) = self.corpus.get(i) {
            return c.clone();
        }
        let mut h = DefaultHasher::new();
        (self.name, seed(), i).hash(&mut h);
        let mut rng = Rng::new(h.finish());
        if self.name != "urdf" || self.seeds.is_empty() {
            return table_case(&mut rng);
        }
        let from = if !self.valid.is_empty() && rng.next_u64() % 4 != 0 { &self.valid } else { &self.seeds };
        let mut text = from[below(&mut rng, from.len())].clone();
        for _ in 0..[1, 1, 1, 2, 2, 3, 4][below(&mut rng, 7)] {
            text = mutate(&mut rng, &text);
            if text.len() > 4_000_000 {
                text.truncate(boundary(&text, 4_000_000));
            }
        }
        let names = link_names(&text);
        let base = chain_option(&mut rng, &names, 0.7);
        let tip = chain_option(&mut rng, &names, 0.2);
        Case::Urdf { text, base, tip }
    }

    fn describe(&self, i: usize) -> String {
        match self.corpus.get(i) {
            Some((p, _)) => format!("corpus file {}", p.display()),
            None => format!("generated case {i} (seed {})", seed()),
        }
    }
}

// ---------------------------------------------------------------------------
// Worker and supervisor

static PANIC_AT: Mutex<String> = Mutex::new(String::new());

/// Runs cases `from..` of `suite`, printing `@@fuzz start i` / `@@fuzz ok i` /
/// `@@fuzz panic i message`.
fn work(suite: &Suite, from: usize) {
    panic::set_hook(Box::new(|info| {
        if let Ok(mut at) = PANIC_AT.lock() {
            *at = info.location().map(|l| l.to_string()).unwrap_or_default();
        }
    }));
    for i in from..suite.len() {
        let case = suite.case(i);
        println!("@@fuzz start {i}");
        match panic::catch_unwind(AssertUnwindSafe(|| run_case(&case))) {
            Ok(loaded) => println!("@@fuzz ok {i} {}", if loaded { "model" } else { "error" }),
            Err(payload) => {
                let message = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                let at = PANIC_AT.lock().map(|s| s.clone()).unwrap_or_default();
                println!("@@fuzz panic {i} at {at}: {}", message.replace('\n', " "));
            }
        }
    }
    println!("@@fuzz end");
}

fn save(suite: &Suite, i: usize) -> PathBuf {
    if let Some((p, _)) = suite.corpus.get(i) {
        return p.clone(); // already a file
    }
    let (text, ext) = encode(&suite.case(i));
    let mut h = DefaultHasher::new();
    text.hash(&mut h);
    let dir = corpus_dir().join("crashes");
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join(format!("rust-{}-{:016x}.{ext}", suite.name, h.finish()));
    std::fs::write(&path, text).expect("write the crashing input");
    path
}

/// A worker process: this test binary, running `test` from case `from`, under an address-space limit.
fn spawn_worker(test: &str, from: usize) -> Option<std::process::Child> {
    let exe = std::env::current_exe().ok()?;
    let args = [test, "--exact", "--nocapture", "--test-threads", "1", "-q"];
    let limited = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {WORKER_MEMORY_KIB} 2>/dev/null; exec \"$0\" \"$@\""))
        .arg(&exe)
        .args(args)
        .env(WORKER, from.to_string())
        .env("RUST_BACKTRACE", "0")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn();
    limited.ok()
}

fn supervise(test: &str, suite_name: &'static str) {
    let suite = Suite::new(suite_name);
    if let Some(from) = std::env::var(WORKER).ok().and_then(|s| s.parse().ok()) {
        work(&suite, from);
        return;
    }
    println!(
        "{suite_name}: {} corpus files + {} generated cases (DIFFIK_FUZZ_CASES), seed {} (DIFFIK_TEST_SEED), \
         {} seed texts",
        suite.corpus.len(),
        suite.generated,
        seed(),
        suite.seeds.len()
    );
    let mut failures: Vec<String> = Vec::new();
    let (mut loaded, mut refused) = (0usize, 0usize);
    let mut from = 0;
    while from < suite.len() && failures.len() < MAX_FAILURES {
        let Some(mut child) = spawn_worker(test, from) else {
            // no shell: run in this process, without the crash and memory protection
            for i in from..suite.len() {
                let case = suite.case(i);
                if panic::catch_unwind(AssertUnwindSafe(|| run_case(&case))).is_err() {
                    failures.push(format!("{}: panic; saved as {}", suite.describe(i), save(&suite, i).display()));
                }
            }
            break;
        };
        let stdout = child.stdout.take().expect("worker stdout");
        let stderr = child.stderr.take().expect("worker stderr");
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let err_reader = std::thread::spawn(move || {
            let mut tail = String::new();
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                tail.push_str(&line);
                tail.push('\n');
                if tail.len() > 4000 {
                    tail.drain(..tail.len() - 2000);
                }
            }
            tail
        });
        let mut current: Option<usize> = None;
        let mut ended = false;
        loop {
            match rx.recv_timeout(CASE_TIMEOUT) {
                Ok(line) => {
                    let words: Vec<&str> = line.splitn(4, ' ').collect();
                    match words.as_slice() {
                        ["@@fuzz", "start", i, ..] => current = i.parse().ok(),
                        ["@@fuzz", "ok", _, outcome] => {
                            loaded += usize::from(*outcome == "model");
                            refused += usize::from(*outcome == "error");
                            current = None;
                        }
                        ["@@fuzz", "panic", i, rest @ ..] => {
                            let i: usize = i.parse().unwrap_or(0);
                            failures.push(format!(
                                "{}: panic {}; saved as {}",
                                suite.describe(i),
                                rest.join(" "),
                                save(&suite, i).display()
                            ));
                            current = None;
                        }
                        ["@@fuzz", "end"] => ended = true,
                        _ => {}
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    let _ = child.kill();
                    if let Some(i) = current {
                        failures.push(format!(
                            "{}: no result after {} s; saved as {}",
                            suite.describe(i),
                            CASE_TIMEOUT.as_secs(),
                            save(&suite, i).display()
                        ));
                    }
                    break;
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        let status = child.wait().expect("worker status");
        let tail = err_reader.join().unwrap_or_default();
        match current {
            Some(i) if !ended && failures.iter().all(|f| !f.starts_with(&suite.describe(i))) => {
                let last = tail.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("").to_string();
                failures.push(format!(
                    "{}: the worker died ({status}; {last}); saved as {}",
                    suite.describe(i),
                    save(&suite, i).display()
                ));
                from = i + 1;
            }
            Some(i) => from = i + 1,
            None if ended => break,
            None => {
                panic!("the fuzz worker ended between cases ({status}):\n{tail}");
            }
        }
    }
    println!("{suite_name}: {loaded} cases loaded a model, {refused} ended in an error, {} failed", failures.len());
    assert!(failures.is_empty(), "{} failing {suite_name} inputs:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn urdf_mutations_load_or_fail_cleanly() {
    supervise("urdf_mutations_load_or_fail_cleanly", "urdf");
}

#[test]
fn dh_tables_and_screws_load_or_fail_cleanly() {
    supervise("dh_tables_and_screws_load_or_fail_cleanly", "tables");
}

#[test]
fn crash_files_round_trip() {
    let mut rng = Rng::new(seed() ^ 0xC0FF_EE00);
    for _ in 0..50 {
        let case = table_case(&mut rng);
        let (text, ext) = encode(&case);
        let dir = std::env::temp_dir().join(format!("diffik-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("case.{ext}"));
        std::fs::write(&path, &text).unwrap();
        let back = decode(&path).unwrap();
        assert_eq!(encode(&back).0, text);
    }
    let urdf = Case::Urdf { text: "<robot name=\"r\"/>".into(), base: Some("a\"b -->".into()), tip: None };
    let dir = std::env::temp_dir().join(format!("diffik-fuzz-{}", std::process::id()));
    let path = dir.join("case.urdf");
    std::fs::write(&path, encode(&urdf).0).unwrap();
    match decode(&path).unwrap() {
        Case::Urdf { base, tip, .. } => assert_eq!((base.as_deref(), tip), (Some("a\"b -->"), None)),
        other => panic!("{other:?}"),
    }
    let _ = std::fs::remove_dir_all(dir);
}
