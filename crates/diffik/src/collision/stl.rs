//! A small, bounded STL reader (binary and ASCII): the triangle vertices,
//! with every size checked against the file before anything is allocated.

use std::io::Read;
use std::path::Path;

use nalgebra::Vector3;

use crate::error::{short, Error, Result};

/// Largest STL file read, bytes (a collision mesh needs far less).
pub const MAX_STL_BYTES: u64 = 256 << 20;

/// Largest triangle count accepted.
pub const MAX_STL_TRIANGLES: usize = 5_000_000;

fn bad(what: &str, reason: String) -> Error {
    Error::invalid("mesh", format!("{}: {reason}", short(what)))
}

/// Reads the STL file at `path`: every triangle's three vertices, in file
/// units.
pub fn read_stl_file(path: &Path) -> Result<Vec<Vector3<f64>>> {
    let what = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|e| bad(&what, format!("cannot open it: {e}")))?;
    let len = file.metadata().map_err(|e| bad(&what, format!("cannot read it: {e}")))?.len();
    if len > MAX_STL_BYTES {
        return Err(bad(
            &what,
            format!("{len} bytes is more than the {MAX_STL_BYTES} read for a collision mesh; simplify it first"),
        ));
    }
    let mut bytes = Vec::new();
    bytes.try_reserve_exact(len as usize).map_err(|_| Error::OutOfMemory {
        what: format!("mesh {}", short(&what)),
        count: len as u128,
        item_bytes: 1,
    })?;
    file.take(MAX_STL_BYTES).read_to_end(&mut bytes).map_err(|e| bad(&what, format!("cannot read it: {e}")))?;
    read_stl(&bytes, &what)
}

/// Parses STL `bytes` (binary when its size is exactly that of the triangle
/// count in its header, ASCII when it starts with `solid`); `what` names it
/// in errors.
pub fn read_stl(bytes: &[u8], what: &str) -> Result<Vec<Vector3<f64>>> {
    if bytes.len() >= 84 {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        let expected = 84 + 50 * count;
        if expected == bytes.len() as u64 {
            return binary(bytes, count as usize, what);
        }
        if !starts_with_solid(bytes) {
            return Err(bad(
                what,
                format!(
                    "not an STL file: as binary its header says {count} triangles ({expected} bytes) but it has {} \
                     bytes, and it does not start with 'solid' as ASCII STL does",
                    bytes.len()
                ),
            ));
        }
    }
    if starts_with_solid(bytes) {
        return ascii(bytes, what);
    }
    Err(bad(what, format!("not an STL file ({} bytes, shorter than a binary header)", bytes.len())))
}

fn starts_with_solid(bytes: &[u8]) -> bool {
    let start = bytes.iter().position(|b| !b.is_ascii_whitespace()).unwrap_or(bytes.len());
    bytes[start..].starts_with(b"solid")
}

fn too_many(what: &str, count: usize) -> Error {
    bad(what, format!("{count} triangles; at most {MAX_STL_TRIANGLES} are read (simplify the mesh)"))
}

fn binary(bytes: &[u8], count: usize, what: &str) -> Result<Vec<Vector3<f64>>> {
    if count == 0 {
        return Err(bad(what, "the binary STL has no triangles".into()));
    }
    if count > MAX_STL_TRIANGLES {
        return Err(too_many(what, count));
    }
    let mut out = Vec::with_capacity(3 * count);
    for (t, tri) in bytes[84..].chunks_exact(50).enumerate() {
        for v in 0..3 {
            let at = 12 + 12 * v;
            let mut p = [0.0; 3];
            for (k, x) in p.iter_mut().enumerate() {
                let o = at + 4 * k;
                *x = f32::from_le_bytes([tri[o], tri[o + 1], tri[o + 2], tri[o + 3]]) as f64;
            }
            if p.iter().any(|x| !x.is_finite()) {
                return Err(bad(what, format!("triangle {t} has a non-finite coordinate")));
            }
            out.push(Vector3::from(p));
        }
    }
    Ok(out)
}

fn ascii(bytes: &[u8], what: &str) -> Result<Vec<Vector3<f64>>> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        bad(
            what,
            format!(
                "ASCII STL must be text; byte {} is not (a binary STL whose size does not match its header?)",
                e.valid_up_to()
            ),
        )
    })?;
    let mut out = Vec::new();
    let mut tokens = text.split_ascii_whitespace();
    while let Some(tok) = tokens.next() {
        if tok != "vertex" {
            continue;
        }
        let mut p = [0.0; 3];
        for x in p.iter_mut() {
            let t =
                tokens.next().ok_or_else(|| bad(what, format!("vertex {} has fewer than 3 coordinates", out.len())))?;
            *x = t
                .parse::<f64>()
                .map_err(|_| bad(what, format!("vertex {}: '{}' is not a number", out.len(), short(t))))?;
            if !x.is_finite() {
                return Err(bad(what, format!("vertex {} has a non-finite coordinate", out.len())));
            }
        }
        if out.len() >= 3 * MAX_STL_TRIANGLES {
            return Err(too_many(what, out.len() / 3 + 1));
        }
        out.try_reserve(1).map_err(|_| Error::OutOfMemory {
            what: format!("mesh {}", short(what)),
            count: out.len() as u128,
            item_bytes: 24,
        })?;
        out.push(Vector3::from(p));
    }
    if out.is_empty() {
        return Err(bad(what, "the ASCII STL has no 'vertex' lines".into()));
    }
    if out.len() % 3 != 0 {
        return Err(bad(what, format!("{} vertices is not a whole number of triangles", out.len())));
    }
    Ok(out)
}
