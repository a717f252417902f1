"""A URDF mutation fuzzer: seeded random structure and attribute mutations of real and small URDFs.

Every case must end in a Model (whose kinematics then contain no NaN) or a DiffikError (MemoryError
is allowed too): never a crash, a hang, a panic or another exception. Cases run in batches in a child
process under a time and an address-space limit; a failing input is saved into corpus/crashes/ (with
its base and tip in a first-line comment, as the Rust fuzzer writes them) and the test fails naming it.
Saved inputs replay first on every later run, unmutated.

Case count: ``DIFFIK_FUZZ_CASES`` (default 300) generated cases plus every corpus file; seed:
``DIFFIK_TEST_SEED``.
"""

from __future__ import annotations

import hashlib
import json
import os
import queue
import random
import re
import tempfile

import pytest

from .conftest import CORPUS, CRASHES, FUZZ_CASES, SEED, ChildProcess, python_argv, reference_file

ENV = {**os.environ, "RUST_BACKTRACE": "0"}  # a panic's message, without pages of backtrace
CASE_TIMEOUT = 10.0  # seconds for one case (a parse and a few FK calls take milliseconds)
BATCH = 100  # cases per child process
MAX_FAILURES = 10  # stop after this many failing inputs

NUMBERS = [
    "nan", "NaN", "inf", "-inf", "1e308", "-1e308", "1e309", "1.7976931348623157e308", "5e-324", "1e-310",
    "-0", "0", "1", "-1", "1e300 1e300 0", "0 0 0", "1 2", "1 2 3 4", "nan nan nan", "inf 0 0",
    "1e308 1e308 1e308", "3.14159265358979323846264338327950288419716939937510", "18446744073709551617",
    "0x10", "1_000", "+-1", "1e", ".", "-", "1,5", "9" * 400,
]  # fmt: skip
STRINGS = [
    "", " ", "\t\n", "a b", "&amp;", "&lt;&gt;", "&#0;", "&#x10FFFF;", "&undefined;", "]]>", "<", "'",
    "é", "\u202e", "\ufeff", "REVOLUTE", "revolute ", "floating", "planar", "spherical", "screw", "x" * 100_000,
]  # fmt: skip
TYPES = ["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical", "screw", "", "Revolute"]
TAGS = ["joint", "link", "origin", "axis", "limit", "parent", "child", "mimic", "visual", "inertial"]

# ---------------------------------------------------------------------------
# Mutations


def _elements(text: str, tag: str) -> list[tuple[int, int]]:
    spans = []
    for m in re.finditer(rf"<{tag}[\s/>]", text):
        start = m.start()
        gt = text.find(">", m.end() - 1)
        if gt < 0:
            break
        if text[gt - 1] == "/":
            spans.append((start, gt + 1))
            continue
        close = text.find(f"</{tag}>", gt)
        if close >= 0:
            spans.append((start, close + len(tag) + 3))
    return spans


def _attributes(text: str, name: str | None = None) -> list[tuple[int, int]]:
    pattern = rf'\b{name}="([^"]*)"' if name else r'="([^"]*)"'
    return [m.span(1) for m in re.finditer(pattern, text)]


def link_names(text: str) -> list[str]:
    return re.findall(r'<link\s+name="([^"]*)"', text)


def _hostile(rng: random.Random) -> str:
    return rng.choice(NUMBERS) if rng.random() < 0.6 else rng.choice(STRINGS)


def _splice(text: str, span: tuple[int, int], new: str) -> str:
    return text[: span[0]] + new + text[span[1] :]


def _any_element(rng: random.Random, text: str) -> tuple[int, int] | None:
    spans = _elements(text, rng.choice(TAGS))
    return rng.choice(spans) if spans else None


def _delete(rng, t):
    s = _any_element(rng, t)
    return _splice(t, s, "") if s else t


def _duplicate(rng, t):
    s = _any_element(rng, t)
    return _splice(t, s, t[s[0] : s[1]] * rng.choice([2, 3, 50])) if s else t


def _swap(rng, t):
    spans = _elements(t, rng.choice(["joint", "link"]))
    if len(spans) < 2:
        return t
    a, b = sorted(rng.sample(spans, 2))
    if a[1] > b[0]:
        return t
    return t[: a[0]] + t[b[0] : b[1]] + t[a[1] : b[0]] + t[a[0] : a[1]] + t[b[1] :]


def _attribute(rng, t):
    spans = _attributes(t)
    return _splice(t, rng.choice(spans), _hostile(rng)) if spans else t


NUMBER = re.compile(r'(?<=[" ])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?(?=[" ])')
FLOATS = ["1e308", "-1e308", "1e300", "5e-324", "1e-310", "-0", "0", "1e154", "-1e154", "nan", "inf", "3e-8", "1e6"]


def _number(rng, t):
    """One number of an attribute (xyz, rpy, limits, ...) replaced by an extreme one; the document
    stays well-formed, so the model often loads and its kinematics get checked."""
    spans = [m.span() for m in NUMBER.finditer(t)]
    return _splice(t, rng.choice(spans), rng.choice(FLOATS)) if spans else t


def _rename_link(rng, t):
    names = link_names(t)
    if not names:
        return t
    old = rng.choice(names)
    new = rng.choice(names) if rng.random() < 0.5 else _hostile(rng)
    hits = [m.span() for m in re.finditer(re.escape(f'name="{old}"'), t)]
    if rng.random() < 0.5:  # every reference too: a consistent rename, maybe onto another name
        return t.replace(f'"{old}"', f'"{new}"')
    return _splice(t, rng.choice(hits), f'name="{new}"') if hits else t


def _reparent(rng, t):
    """Another link as a joint's parent or child: cycles, forests, links with two parents."""
    names = link_names(t)
    spans = [m.span(1) for m in re.finditer(r'<(?:parent|child)\s+link="([^"]*)"', t)]
    if not names or not spans:
        return t
    return _splice(t, rng.choice(spans), rng.choice(names))


def _joint_type(rng, t):
    spans = _attributes(t, "type")
    return _splice(t, rng.choice(spans), rng.choice(TYPES)) if spans else t


def _truncate(rng, t):
    return t[: rng.randrange(len(t) + 1)]


def _nest(rng, t):
    depth = rng.choice([10, 100, 1000, 20_000, 100_000])
    at = rng.randrange(len(t) + 1)
    close = "</x>" * depth if rng.random() < 0.5 else ""
    return t[:at] + "<x>" * depth + close + t[at:]


def _entity(rng, t):
    size, refs = rng.choice([1, 100, 10_000]), rng.choice([1, 100, 10_000])
    body = re.sub(r"^\s*<\?xml[^>]*\?>", "", t)
    at = body.find("<link")
    at = at if at >= 0 else 0
    where = rng.choice(["text", "attribute"])
    refs_text = (
        "&e;" * refs if where == "text" else f'<visual><geometry><box size="{"&e;" * refs}"/></geometry></visual>'
    )
    return f'<!DOCTYPE robot [<!ENTITY e "{"x" * size}">]>' + body[:at] + refs_text + body[at:]


def _bytes(rng, t):
    chars = list(t)
    for _ in range(rng.randint(1, 8)):
        at = rng.randrange(len(chars) + 1)
        c = rng.choice("<>/=\"'&;!?[]- \n\x00\ufffdx9.e")
        op = rng.random()
        if op < 0.33 and at < len(chars):
            chars[at] = c
        elif op < 0.66 and at < len(chars):
            del chars[at]
        else:
            chars.insert(at, c)
    return "".join(chars)


def _range(rng, t):
    a = rng.randrange(len(t) + 1)
    b = min(len(t), a + rng.randrange(200))
    return t[:a] + t[b:] if rng.random() < 0.5 else t[:b] + t[a:b] + t[b:]


def _mimic(rng, t):
    spans = _elements(t, "joint")
    if not spans:
        return t
    s, e = rng.choice(spans)
    close = t.rfind("</joint>", s, e)
    at = close if close >= 0 else e
    mimic = f'<mimic joint="{_hostile(rng)}" multiplier="{rng.choice(NUMBERS)}" offset="{rng.choice(NUMBERS)}"/>'
    return t[:at] + mimic + t[at:]


def _root(rng, t):
    return t.replace("<robot", rng.choice(["<model", "<sdf><robot", "<robot><robot"]), 1)


MUTATIONS = [
    _number, _number, _number, _number, _number, _delete, _duplicate, _swap, _attribute, _attribute, _attribute, _rename_link, _reparent, _reparent,
    _joint_type, _truncate, _nest, _entity, _bytes, _range, _mimic, _root,
]  # fmt: skip


def _option(rng: random.Random, names: list[str], none: float) -> str | None:
    """None (the root, the single leaf) with probability `none`, else mostly a link of the document,
    sometimes a hostile name."""
    r = rng.random()
    if r < none:
        return None
    if r < 0.9 and names:
        return rng.choice(names)
    return _hostile(rng)


def generate(seeds: list[str], count: int, seed: int, valid: list[str]) -> list[dict]:
    """`count` cases, each from one seed text (from `valid`, documents that load, 3 times in 4)."""
    cases = []
    for i in range(count):
        rng = random.Random(f"diffik-urdf-mutations/{seed}/{i}")
        text = rng.choice(valid if valid and rng.random() < 0.75 else seeds)
        for _ in range(rng.choice([1, 1, 1, 2, 2, 3, 4])):
            text = rng.choice(MUTATIONS)(rng, text)[:4_000_000]
        names = link_names(text)
        cases.append(
            {"text": text, "base": _option(rng, names, 0.7), "tip": _option(rng, names, 0.2), "from": f"case {i}"}
        )
    return cases


# ---------------------------------------------------------------------------
# Corpus and crash files (the header format is the Rust fuzzer's)

HEADER = re.compile(r"^<!-- diffik-fuzz base=(\S+) tip=(\S+) -->")


def _unhex(word: str) -> str | None:
    return bytes.fromhex(word[4:]).decode("utf-8", "replace") if word.startswith("hex:") else None


def _hex(name: str | None) -> str:
    return "none" if name is None else "hex:" + name.encode("utf-8", "surrogatepass").hex()


def read_case(path) -> dict:
    text = path.read_bytes().decode("utf-8", "replace")
    m = HEADER.match(text)
    base, tip = (_unhex(m.group(1)), _unhex(m.group(2))) if m else (None, None)
    return {"text": text, "base": base, "tip": tip, "from": str(path.relative_to(CORPUS.parent))}


def corpus_files() -> list:
    return sorted(p for p in CORPUS.glob("*") if p.suffix in (".urdf", ".xml")) + sorted(
        p for p in CRASHES.glob("*") if p.suffix in (".urdf", ".xml")
    )


def save_crash(case: dict) -> str:
    if case["from"].startswith("corpus"):
        return case["from"]  # already a file
    header = ""
    if case["base"] is not None or case["tip"] is not None:
        header = f"<!-- diffik-fuzz base={_hex(case['base'])} tip={_hex(case['tip'])} -->\n"
    data = (header + case["text"]).encode("utf-8", "surrogatepass")
    CRASHES.mkdir(parents=True, exist_ok=True)
    path = CRASHES / f"py-urdf-{hashlib.sha1(data).hexdigest()[:16]}.urdf"
    path.write_bytes(data)
    return str(path.relative_to(CORPUS.parent))


# ---------------------------------------------------------------------------
# The worker: loads each case, exercises a model, reports one line per case

WORKER = """
cases = _json.load(open(_sys.argv[1]))
first, end = int(_sys.argv[2]), int(_sys.argv[3])


def _nan(name, a):
    return name if np.isnan(np.asarray(a)).any() else None


for i in range(first, end):
    c = cases[i]
    print("@@start", i, flush=True)
    try:
        m = dk.Model.from_urdf_string(c["text"], base=c["base"], tip=c["tip"])
        q = m.neutral()
        Q = m.random_configurations(3, seed=1)
        bad = _nan("neutral", q) or _nan("random_configurations", Q) or _nan("lower", m.lower) or _nan("upper", m.upper)
        for name, value in [
            ("fk", lambda: m.fk(q)),
            ("jacobian", lambda: m.jacobian(q)),
            ("fk batch", lambda: m.fk(Q)),
            ("jacobian batch", lambda: m.jacobian(Q, reference="body")),
            ("fk_all", lambda: list(m.fk_all(q))),
        ]:
            if bad:
                break
            try:
                bad = _nan(name, value())
            except dk.DiffikError:
                pass
        outcome = "nan " + bad if bad else "model"
    except (dk.DiffikError, MemoryError) as e:
        outcome = "error " + type(e).__name__
    except BaseException as e:
        outcome = "bad " + type(e).__name__ + ": " + str(e)[:300].replace("\\n", " ")
    print("@@done", i, outcome, flush=True)
print("@@end", flush=True)
"""


def _reason(stderr: str) -> str:
    """The line of a dead child's stderr that says why: a failed allocation, a panic, a stack overflow."""
    lines = [x.strip() for x in stderr.splitlines() if x.strip()]
    for line in lines:
        if re.search(r"memory allocation|panicked|overflow|fatal|abort|Error", line):
            return line[:300]
    return lines[-1][:300] if lines else "nothing on stderr"


def run_cases(cases: list[dict]) -> tuple[list[str], dict[str, int]]:
    """Runs every case; returns the failures (each naming its saved file) and outcome counts."""
    failures: list[str] = []
    counts: dict[str, int] = {}
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(cases, f)
        path = f.name
    i = 0
    while i < len(cases) and len(failures) < MAX_FAILURES:
        end = min(len(cases), i + BATCH)
        child = ChildProcess(python_argv(WORKER) + [path, str(i), str(end)], memory=2 << 30, env=ENV)
        current = None
        while True:
            try:
                line = child.next_line(CASE_TIMEOUT)
            except queue.Empty:
                child.kill()
                failures.append(
                    f"{cases[current]['from']}: no result after {CASE_TIMEOUT} s -> {save_crash(cases[current])}"
                )
                break
            if line is None or line == "@@end":
                break
            words = line.split(" ", 3)
            if words[0] == "@@start":
                current = int(words[1])
            elif words[0] == "@@done":
                k, outcome = int(words[1]), " ".join(words[2:])
                counts[outcome.split(" ")[0]] = counts.get(outcome.split(" ")[0], 0) + 1
                if outcome.startswith(("bad", "nan")):
                    failures.append(f"{cases[k]['from']}: {outcome} -> {save_crash(cases[k])}")
                current = None
        out = child.wait(5)
        if current is not None and not child.timed_out:
            why = _reason(out.stderr)
            status = out.describe().splitlines()[0]
            failures.append(f"{cases[current]['from']}: the {status} ({why}) -> {save_crash(cases[current])}")
        i = (current + 1) if current is not None else end
    return failures, counts


#: Corpus files that describe a loadable chain (the others are refused as they are).
VALID_SEEDS = ("minimal.urdf", "all_joint_types.urdf", "two_arms.urdf")


def test_urdf_mutations_load_or_fail_cleanly():
    files = [p for p in sorted(CORPUS.glob("*.urdf")) if p.stat().st_size < 400_000]
    seeds = [p.read_text(errors="replace") for p in files]
    valid = [p.read_text() for p in files if p.name in VALID_SEEDS]
    for name in ("panda", "ur5", "iiwa"):
        try:
            valid.append(reference_file(name).read_text())
        except pytest.skip.Exception:
            pass
    cases = [read_case(p) for p in corpus_files()] + generate(seeds + valid, FUZZ_CASES, SEED, valid)
    failures, counts = run_cases(cases)
    print(f"{len(cases)} cases ({FUZZ_CASES} generated, seed {SEED}): {counts}")
    assert not failures, f"{len(failures)} failing inputs (saved under {CRASHES}):\n" + "\n".join(failures)
