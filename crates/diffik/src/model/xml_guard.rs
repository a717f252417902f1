//! A streaming check of URDF text before the URDF reader sees it, so that
//! hostile documents are refused in time and memory linear in their size:
//! entity declarations (whose expansion can grow a small file without bound)
//! are refused unread, element nesting is bounded (the reader recurses per
//! level), and the root element must be `<robot>`.

use xml::common::Position;
use xml::reader::{ParserConfig, XmlEvent};

use crate::error::{short, Error, Result};

/// Deepest element nesting accepted. A URDF needs six levels
/// (`robot/link/visual/geometry/mesh`, or `gazebo/plugin/...` a few more);
/// this leaves room for vendor extensions.
pub const MAX_URDF_DEPTH: usize = 64;

/// Checks `text` as described in the module docs; the error names the line.
pub(crate) fn check(text: &str) -> Result<()> {
    if let Some(at) = text.find("<!ENTITY") {
        return Err(Error::Urdf(format!(
            "line {}: entity declarations (<!ENTITY ...>) are not supported in URDF; \
             write the values out instead",
            line_of(text, at)
        )));
    }
    let mut reader = ParserConfig::new()
        .max_entity_expansion_length(0)
        .coalesce_characters(false)
        .ignore_comments(true)
        .create_reader(text.as_bytes());
    let mut depth = 0usize;
    loop {
        let event = reader.next();
        let at = reader.position();
        let where_ = || format!("line {}, column {}", at.row + 1, at.column + 1);
        match event {
            Ok(XmlEvent::StartElement { name, .. }) => {
                if depth == 0 && name.local_name != "robot" {
                    return Err(Error::Urdf(format!(
                        "{}: the root element is <{}>; a URDF's root element is <robot name=\"...\">",
                        where_(),
                        short(&name.local_name)
                    )));
                }
                depth += 1;
                if depth > MAX_URDF_DEPTH {
                    return Err(Error::Urdf(format!(
                        "{}: elements nested deeper than {MAX_URDF_DEPTH} levels; a URDF needs about six",
                        where_()
                    )));
                }
            }
            Ok(XmlEvent::EndElement { .. }) => depth = depth.saturating_sub(1),
            Ok(XmlEvent::EndDocument) => return Ok(()),
            Ok(_) => {}
            Err(e) => return Err(Error::Urdf(format!("cannot parse the XML ({}): {}", where_(), e.msg()))),
        }
    }
}

/// 1-based line of byte offset `at`.
fn line_of(text: &str, at: usize) -> usize {
    text.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1
}
