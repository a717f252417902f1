//! A [`CollisionModel`] from the `<collision>` elements of a URDF: spheres,
//! boxes, cylinders (as the capsule of the same radius and length, which
//! holds the cylinder), capsules, and STL meshes (as their convex hull, or a
//! fitted capsule), placed by `<origin>` in their link's frame.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use super::fit::fit_capsule;
use super::model::{CollisionModel, Geometry};
use super::shapes::Shape;
use super::stl::read_stl_file;
use crate::error::{short, Error, Result};
use crate::spatial::SE3;
use crate::Model;

/// How a mesh becomes a convex shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MeshMode {
    /// The convex hull of its vertices (holds the mesh exactly).
    #[default]
    Hull,
    /// The capsule fitted to its vertices (holds the mesh; coarser, faster).
    Capsule,
}

impl MeshMode {
    /// Parses "hull" or "capsule".
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "hull" => Ok(MeshMode::Hull),
            "capsule" => Ok(MeshMode::Capsule),
            _ => Err(Error::UnknownName {
                kind: "mesh mode",
                name: name.to_string(),
                available: vec!["hull".into(), "capsule".into()],
            }),
        }
    }
}

/// Options of [`CollisionModel::from_urdf_str`].
#[derive(Debug, Clone, Default)]
pub struct CollisionUrdfOptions {
    /// Directories searched for `package://NAME/rest`: `DIR/NAME/rest`, or
    /// `DIR/rest` when DIR itself is named NAME (as Pinocchio's `package_dirs`).
    pub package_dirs: Vec<PathBuf>,
    /// Directory that relative mesh paths start from (the URDF's own, for a file).
    pub base_dir: Option<PathBuf>,
    /// How meshes become convex shapes.
    pub mesh: MeshMode,
    /// Self-collision pairs by geometry name; `None` for the default pairs.
    pub pairs: Option<Vec<(String, String)>>,
}

impl CollisionModel {
    /// The collision model of a URDF file's `<collision>` elements on
    /// `model`'s frames; relative mesh paths start at the file's directory.
    pub fn from_urdf_file(model: &Model, path: impl AsRef<Path>, options: &CollisionUrdfOptions) -> Result<Self> {
        let path = path.as_ref();
        let text =
            std::fs::read_to_string(path).map_err(|e| Error::Urdf(format!("cannot read '{}': {e}", path.display())))?;
        let mut options = options.clone();
        if options.base_dir.is_none() {
            options.base_dir = path.parent().map(Path::to_path_buf);
        }
        Self::from_urdf_str(model, &text, &options)
    }

    /// The collision model of URDF text's `<collision>` elements on
    /// `model`'s frames. Geometry names are the element's `name` when it is
    /// unique, else `LINK_K` (K counting the link's elements from 0). Links
    /// that are not frames of `model` are skipped and listed in
    /// [`CollisionModel::skipped_links`].
    pub fn from_urdf_str(model: &Model, text: &str, options: &CollisionUrdfOptions) -> Result<Self> {
        crate::model::check_urdf_text(text)?;
        let robot = urdf_rs::read_from_string(text).map_err(|e| Error::Urdf(format!("cannot parse the XML: {e}")))?;
        let mut geometries: Vec<Geometry> = Vec::new();
        let mut skipped = Vec::new();
        for link in &robot.links {
            if link.collision.is_empty() {
                continue;
            }
            let Ok(frame) = model.frame_id(&link.name) else {
                skipped.push(link.name.clone());
                continue;
            };
            for (k, c) in link.collision.iter().enumerate() {
                let fallback = format!("{}_{k}", link.name);
                let name = match &c.name {
                    Some(n) if !n.is_empty() && !geometries.iter().any(|g| &g.name == n) => n.clone(),
                    _ => fallback,
                };
                let mut name = name;
                while geometries.iter().any(|g| g.name == name) {
                    name.push('_');
                }
                let where_ = format!("collision {k} of link '{}'", short(&link.name));
                let shape = shape_of(&c.geometry, options, &where_)?;
                let placement = SE3::from_xyz_rpy(c.origin.xyz.0, c.origin.rpy.0);
                geometries.push(Geometry { name, frame, placement, shape });
            }
        }
        let mut cm = CollisionModel::new(model, geometries, options.pairs.as_deref())?;
        cm.skipped_links = skipped;
        Ok(cm)
    }
}

fn shape_of(g: &urdf_rs::Geometry, options: &CollisionUrdfOptions, where_: &str) -> Result<Shape> {
    use urdf_rs::Geometry as G;
    let in_context = |e: Error| match e {
        Error::InvalidParameter { name, reason } => Error::Urdf(format!("{where_}: {name}: {reason}")),
        Error::NonFinite { what, value, .. } => Error::Urdf(format!("{where_}: {what} is {value}; it must be finite")),
        other => other,
    };
    match g {
        G::Sphere { radius } => Shape::sphere(*radius).map_err(in_context),
        G::Box { size } => Shape::cuboid(Vector3::from(size.0) * 0.5).map_err(in_context),
        G::Cylinder { radius, length } | G::Capsule { radius, length } => {
            Shape::capsule(*radius, *length).map_err(in_context)
        }
        G::Mesh { filename, scale } => {
            let path = resolve(filename, options, where_)?;
            let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
            if ext != "stl" {
                return Err(Error::Urdf(format!(
                    "{where_}: mesh '{}' is not an STL file; only STL collision meshes are read \
                     (convert it, or use primitives)",
                    short(filename)
                )));
            }
            let s = scale.map(|s| Vector3::from(s.0)).unwrap_or(Vector3::repeat(1.0));
            if s.iter().any(|v| !v.is_finite() || *v == 0.0) {
                return Err(Error::Urdf(format!("{where_}: mesh scale {s:?} must be finite and non-zero")));
            }
            let mut points = read_stl_file(&path).map_err(in_context)?;
            for p in points.iter_mut() {
                *p = p.component_mul(&s);
            }
            let shape = match options.mesh {
                MeshMode::Hull => Shape::convex_hull(&points),
                MeshMode::Capsule => fit_capsule(&points),
            };
            shape.map_err(|e| match e {
                Error::InvalidParameter { reason, .. } => {
                    Error::Urdf(format!("{where_}: mesh '{}': {reason}", short(filename)))
                }
                other => other,
            })
        }
    }
}

/// Refuses a `package://` name whose package or path would leave the
/// package directories (`..`, an absolute path, a drive prefix): a URDF's
/// mesh names choose files only inside the directories it was given.
pub(crate) fn check_inside_package(filename: &str, package: &str, inner: &str, where_: &str) -> Result<()> {
    use std::path::Component;
    let package_ok = !package.is_empty()
        && matches!(Path::new(package).components().collect::<Vec<_>>().as_slice(), [Component::Normal(_)]);
    let inner_ok = Path::new(inner).components().all(|c| matches!(c, Component::Normal(_) | Component::CurDir));
    if package_ok && inner_ok && !package.contains('\\') && !inner.contains('\\') {
        return Ok(());
    }
    Err(Error::Urdf(format!(
        "{where_}: mesh '{}' leaves its package (a package name and a path inside it, without '..' or a leading '/', \
         are expected: package://NAME/path/to/mesh.stl)",
        short(filename)
    )))
}

/// The file a mesh `filename` names: `package://NAME/rest` through the
/// package directories, `file://path`, an absolute path, or a path relative
/// to the base directory.
fn resolve(filename: &str, options: &CollisionUrdfOptions, where_: &str) -> Result<PathBuf> {
    if let Some(rest) = filename.strip_prefix("package://") {
        let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
        check_inside_package(filename, package, inner, where_)?;
        let mut tried = Vec::new();
        for dir in &options.package_dirs {
            let candidates = [dir.join(package).join(inner), dir.join(inner)];
            for (i, c) in candidates.iter().enumerate() {
                if i == 1 && dir.file_name().and_then(|n| n.to_str()) != Some(package) {
                    continue;
                }
                if c.is_file() {
                    return Ok(c.clone());
                }
                tried.push(c.display().to_string());
            }
        }
        let hint = if options.package_dirs.is_empty() {
            "no package_dirs were given; pass the directory that holds the package".to_string()
        } else {
            format!("tried {}", tried.join(", "))
        };
        return Err(Error::Urdf(format!(
            "{where_}: cannot find mesh '{}' of package '{}': {hint}",
            short(filename),
            short(package)
        )));
    }
    let plain = filename.strip_prefix("file://").unwrap_or(filename);
    let path = PathBuf::from(plain);
    let path = if path.is_absolute() {
        path
    } else {
        match &options.base_dir {
            Some(base) => base.join(path),
            None => path,
        }
    };
    if path.is_file() {
        Ok(path)
    } else {
        Err(Error::Urdf(format!(
            "{where_}: mesh file '{}' does not exist{}",
            path.display(),
            if options.base_dir.is_none() { " (relative paths start at the working directory here)" } else { "" }
        )))
    }
}
