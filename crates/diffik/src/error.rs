//! The one error type of the crate. Every message says what was expected,
//! what was given, and how to fix it.

/// Errors returned by diffik. Not converging is never an error: solvers
/// report it as a status in their result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The URDF text could not be parsed or describes something unsupported.
    #[error("URDF error: {0}")]
    Urdf(String),

    /// A link, joint or frame name that the model does not have.
    #[error("unknown {kind} '{}'; valid names: {}", short(.name), names_near(.name, .available))]
    UnknownName {
        /// "link", "frame", "joint", "robot", ...
        kind: &'static str,
        /// The name that was asked for.
        name: String,
        /// The names that exist.
        available: Vec<String>,
    },

    /// An input of the wrong size.
    #[error("expected {expected} {what}, got {got}")]
    SizeMismatch {
        /// What was counted, e.g. "joint values".
        what: String,
        /// The size the model needs.
        expected: usize,
        /// The size given.
        got: usize,
    },

    /// NaN or infinity in an input.
    #[error("{what} must be finite, got {value} at index {index}")]
    NonFinite {
        /// The input, e.g. "q".
        what: String,
        /// Index of the first non-finite entry.
        index: usize,
        /// The offending value.
        value: f64,
    },

    /// A parameter outside its valid range or otherwise unusable.
    #[error("invalid {name}: {reason}")]
    InvalidParameter {
        /// The parameter's name.
        name: String,
        /// Why it is invalid and what would be valid.
        reason: String,
    },

    /// Memory for a result of this size could not be had (Python's
    /// `MemoryError`). Ask for fewer items, or work in chunks.
    #[error("cannot allocate {what}: {count} items of {item_bytes} bytes ({}) do not fit in memory; ask for fewer, or work in chunks", human_bytes(*.count, *.item_bytes))]
    OutOfMemory {
        /// What was to be allocated, e.g. "random configurations".
        what: String,
        /// How many items were asked for.
        count: u128,
        /// Size of one item in bytes.
        item_bytes: u128,
    },

    /// Long work stopped because its caller asked (Python's
    /// `KeyboardInterrupt` on Ctrl-C).
    #[error("interrupted")]
    Interrupted,

    /// A quantity is undefined at this configuration (e.g. the analytical
    /// Jacobian at gimbal lock, a closed-form inverse of a rank-deficient J).
    #[error("singular: {0}")]
    Singular(String),
}

fn human_bytes(count: u128, item_bytes: u128) -> String {
    match count.checked_mul(item_bytes) {
        Some(b) if b < 1 << 30 => format!("{:.1} MB", b as f64 / 1e6),
        Some(b) => format!("{:.1} GB", b as f64 / 1e9),
        None => "more than 2^128 bytes".into(),
    }
}

/// A vector of `count` items of `item_len` f64 each, with room reserved
/// up front; a size that overflows or cannot be allocated is an
/// [`Error::OutOfMemory`] instead of an abort.
pub(crate) fn try_vec(what: &str, count: usize, item_len: usize) -> Result<Vec<f64>> {
    let oom = || Error::OutOfMemory { what: what.to_string(), count: count as u128, item_bytes: 8 * item_len as u128 };
    let len = count.checked_mul(item_len).ok_or_else(oom)?;
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| oom())?;
    Ok(v)
}

/// Shorthand for `Result<T, diffik::Error>`.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub(crate) fn invalid(name: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidParameter { name: name.into(), reason: reason.into() }
    }
}

/// Checks that `values` has `expected` entries, all finite.
pub(crate) fn check_vector(what: &str, values: &[f64], expected: usize) -> Result<()> {
    if values.len() != expected {
        return Err(Error::SizeMismatch { what: what.to_string(), expected, got: values.len() });
    }
    check_finite(what, values)
}

/// Checks that every entry of `values` is finite.
pub(crate) fn check_finite(what: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFinite { what: what.to_string(), index, value: values[index] }),
        None => Ok(()),
    }
}

/// A number as a Python user reads it in a message: `0`, `0.5708`, `2.50e-04`,
/// `3.10e+12`, `inf`, `nan` (Rust's own formats print `0e0` or every digit).
pub(crate) fn readable(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return if x.is_nan() {
            "nan".into()
        } else if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    if (1e-3..1e6).contains(&x.abs()) {
        let s = format!("{x:.4}");
        return s.trim_end_matches('0').trim_end_matches('.').to_string();
    }
    sci(x, 2)
}

/// `x` in scientific notation with `digits` decimals, exponent as Python
/// writes it: `1.234e-05`, `0.000e+00`.
pub(crate) fn sci(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return readable(x);
    }
    let s = format!("{x:.digits$e}");
    match s.split_once('e') {
        Some((mantissa, exp)) => {
            let e: i32 = exp.parse().unwrap_or(0);
            format!("{mantissa}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
        }
        None => s,
    }
}

/// `x` as Python's `repr` writes a float: positional from 1e-4 to below 1e16
/// (`0.0001`, `2.5`), else scientific with a signed two-digit exponent
/// (`1e-10`, `1.5e-07`, `1e+20`), so that messages read as numbers do in Python.
pub(crate) fn py_float(x: f64) -> String {
    if !x.is_finite() {
        return readable(x);
    }
    let a = x.abs();
    if a == 0.0 || (1e-4..1e16).contains(&a) {
        return format!("{x}");
    }
    let s = format!("{x:e}");
    match s.split_once('e') {
        Some((mantissa, exp)) => {
            let e: i32 = exp.parse().unwrap_or(0);
            format!("{mantissa}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
        }
        None => s,
    }
}

/// A user-given text cut to a length fit for a message.
pub(crate) fn short(text: &str) -> String {
    const MAX: usize = 80;
    match text.char_indices().nth(MAX) {
        None => text.to_string(),
        Some((cut, _)) => format!("{}... ({} characters)", &text[..cut], text.chars().count()),
    }
}

/// How many names a message lists.
const NAMES_SHOWN: usize = 50;

/// Names joined for a message: each cut by [`short`], at most 50 of them.
pub(crate) fn name_list(names: &[String]) -> String {
    let mut out: Vec<String> = names.iter().take(NAMES_SHOWN).map(|n| short(n)).collect();
    if names.len() > NAMES_SHOWN {
        out.push(format!("and {} more", names.len() - NAMES_SHOWN));
    }
    out.join(", ")
}

/// [`name_list`]; when there are more names than it shows, those that
/// contain `asked` (or that `asked` contains), ignoring case, first: in a
/// tree of a hundred frames the one meant is then in the message.
pub(crate) fn names_near(asked: &str, names: &[String]) -> String {
    if names.len() <= NAMES_SHOWN {
        return name_list(names);
    }
    let asked = asked.to_lowercase();
    let near = |n: &String| {
        let n = n.to_lowercase();
        // a name of one or two letters is in too many others to point at one
        asked.chars().count() >= 3 && (n.contains(&asked) || (n.chars().count() >= 3 && asked.contains(&n)))
    };
    let (mut first, rest): (Vec<String>, Vec<String>) = names.iter().cloned().partition(near);
    first.extend(rest);
    name_list(&first)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_as_a_python_reader_writes_them() {
        assert_eq!(readable(0.57081), "0.5708");
        assert_eq!(readable(2.0), "2");
        assert_eq!(readable(0.0), "0");
        assert_eq!(readable(-2.236_067_977_499_789_4), "-2.2361");
        assert_eq!(readable(2.5e-4), "2.50e-04");
        assert_eq!(readable(3.1e12), "3.10e+12");
        assert_eq!(readable(1e300), "1.00e+300");
        assert_eq!((readable(f64::INFINITY), readable(f64::NAN)), ("inf".to_string(), "nan".to_string()));
        assert_eq!(sci(0.0, 4), "0.0000e+00");
        assert_eq!(sci(1.234_56e-5, 3), "1.235e-05");
    }

    #[test]
    fn constants_print_as_pythons_repr() {
        // repr(1e-10), repr(1e-6), repr(1e-4), repr(0.01), repr(1.5e-7), repr(1e20), repr(2.5)
        assert_eq!(py_float(1e-10), "1e-10");
        assert_eq!(py_float(1e-6), "1e-06");
        assert_eq!(py_float(1e-4), "0.0001");
        assert_eq!(py_float(0.01), "0.01");
        assert_eq!(py_float(-1.5e-7), "-1.5e-07");
        assert_eq!(py_float(1e20), "1e+20");
        assert_eq!(py_float(2.5), "2.5");
        assert_eq!(py_float(f64::NAN), "nan");
    }

    #[test]
    fn an_unknown_name_lists_the_names_that_contain_it_first() {
        let names: Vec<String> = (0..100).map(|i| format!("link_{i}")).chain(["left_sole_link".into()]).collect();
        let message = Error::UnknownName { kind: "frame", name: "Left_Sole".into(), available: names }.to_string();
        assert!(message.starts_with("unknown frame 'Left_Sole'; valid names: left_sole_link, link_0,"), "{message}");
        assert!(message.ends_with("and 51 more"), "{message}");
    }
}
