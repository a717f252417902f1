//! The generators of the parser fuzzer: hostile numbers and strings, URDF
//! mutations (attributes, structure, truncation, nesting, entities) and
//! random DH tables and screw axes.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::*;
// ---------------------------------------------------------------------------
// Hostile values

pub(crate) const NUMBERS: &[&str] = &[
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

pub(crate) const STRINGS: &[&str] = &[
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

pub(crate) const TYPES: &[&str] =
    &["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical", "screw", "", "Revolute"];

pub(crate) fn hostile_value(rng: &mut Rng) -> String {
    match rng.next_u64() % 4 {
        0 | 1 => pick(rng, NUMBERS).to_string(),
        2 => pick(rng, STRINGS).to_string(),
        _ => {
            let n = [1usize, 10, 1000, 100_000][(rng.next_u64() % 4) as usize];
            "9".repeat(n)
        }
    }
}

pub(crate) fn hostile_f64(rng: &mut Rng) -> f64 {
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

pub(crate) fn pick<'a>(rng: &mut Rng, items: &'a [&'a str]) -> &'a str {
    items[(rng.next_u64() % items.len() as u64) as usize]
}

pub(crate) fn below(rng: &mut Rng, n: usize) -> usize {
    if n == 0 {
        0
    } else {
        (rng.next_u64() % n as u64) as usize
    }
}

// ---------------------------------------------------------------------------
// URDF mutations

/// Byte spans `[start, end)` of the elements `<tag ...>...</tag>` or `<tag .../>`.
pub(crate) fn elements(text: &str, tag: &str) -> Vec<(usize, usize)> {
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
pub(crate) fn attribute_values(text: &str, name: Option<&str>) -> Vec<(usize, usize)> {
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

pub(crate) fn link_names(text: &str) -> Vec<String> {
    let mut names = Vec::new();
    for (s, e) in elements(text, "link") {
        if let Some(&(vs, ve)) = attribute_values(&text[s..e], Some("name")).first() {
            names.push(text[s + vs..s + ve].to_string());
        }
    }
    names
}

pub(crate) fn replace_span(text: &str, (s, e): (usize, usize), with: &str) -> String {
    let mut out = String::with_capacity(text.len() + with.len());
    out.push_str(&text[..s]);
    out.push_str(with);
    out.push_str(&text[e..]);
    out
}

/// A char boundary at or below `i`.
pub(crate) fn boundary(text: &str, mut i: usize) -> usize {
    i = i.min(text.len());
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

pub(crate) fn any_element(rng: &mut Rng, text: &str) -> Option<(usize, usize)> {
    let tags = ["joint", "link", "origin", "axis", "limit", "parent", "child", "mimic", "visual", "inertial"];
    let tag = tags[below(rng, tags.len())];
    let spans = elements(text, tag);
    if spans.is_empty() {
        None
    } else {
        Some(spans[below(rng, spans.len())])
    }
}

pub(crate) fn mutate(rng: &mut Rng, text: &str) -> String {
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
pub(crate) fn chain_option(rng: &mut Rng, names: &[String], none: f64) -> Option<String> {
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
pub(crate) fn numbers(text: &str) -> Vec<(usize, usize)> {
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
pub(crate) struct Table<'a> {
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

pub(crate) fn table_case(rng: &mut Rng) -> Case {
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
