//! Corpus files and crash files of the parser fuzzer: reading the seed
//! corpus, writing a failing case so that it replays on every later run.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::*;
// ---------------------------------------------------------------------------
// Corpus files and crash files
//
// A URDF crash file may start with `<!-- diffik-fuzz base=B tip=T -->`, B and T
// `none` or `hex:` and the name's UTF-8 bytes in hex. A table crash file
// (`.dh`, `.screws`) holds one line per field, values as Rust prints them.

pub(crate) fn hex(s: &Option<String>) -> String {
    match s {
        None => "none".into(),
        Some(s) => format!("hex:{}", s.bytes().map(|b| format!("{b:02x}")).collect::<String>()),
    }
}

pub(crate) fn unhex(s: &str) -> Option<String> {
    let h = s.strip_prefix("hex:")?;
    let bytes: Vec<u8> =
        (0..h.len() / 2).filter_map(|i| u8::from_str_radix(h.get(2 * i..2 * i + 2)?, 16).ok()).collect();
    Some(String::from_utf8_lossy(&bytes).into_owned())
}

pub(crate) fn floats(words: &[&str]) -> Vec<f64> {
    words.iter().map(|w| w.parse::<f64>().unwrap_or(f64::NAN)).collect()
}

pub(crate) fn encode(case: &Case) -> (String, &'static str) {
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

pub(crate) fn decode(path: &Path) -> Option<Case> {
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

pub(crate) fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| rd.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_file()).collect())
        .unwrap_or_default();
    files.sort();
    files
}

/// The corpus and crash files of one suite, as cases.
pub(crate) fn corpus_cases(urdf: bool) -> Vec<(PathBuf, Case)> {
    let dir = corpus_dir();
    files_in(&dir)
        .into_iter()
        .chain(files_in(&dir.join("crashes")))
        .filter_map(|p| decode(&p).map(|c| (p, c)))
        .filter(|(_, c)| matches!(c, Case::Urdf { .. }) == urdf)
        .collect()
}

/// The real robot descriptions, when installed: `DIFFIK_ROBOT_DATA`, then Python's site-packages.
pub(crate) fn reference_urdfs() -> Vec<String> {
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
