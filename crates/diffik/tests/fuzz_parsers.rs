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
mod fuzz;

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

use fuzz::corpus::*;
use fuzz::generate::*;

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
            Model::from_urdf_str(text, &UrdfOptions { base: base.clone(), tip: tip.clone(), ..Default::default() })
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
