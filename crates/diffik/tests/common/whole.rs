//! Whole robots of example-robot-data for the integration tests: where the
//! package is, loading a URDF (the test skips when it is absent), and the
//! checks every whole-robot test makes of a configuration.

use std::path::PathBuf;

use diffik::{FloatingBase, FrameId, JointKind, Model, UrdfOptions, SE3};

const ERD: &str = "cmeel.prefix/share/example-robot-data/robots";

/// `DIFFIK_ROBOT_DATA`'s directories, then the Python site-packages.
fn data_roots() -> Vec<PathBuf> {
    let mut roots: Vec<PathBuf> =
        std::env::var_os("DIFFIK_ROBOT_DATA").map(|v| std::env::split_paths(&v).collect()).unwrap_or_default();
    let script = "import site; print('\\n'.join(site.getsitepackages() + [site.getusersitepackages()]))";
    for python in ["python3", "python"] {
        if let Ok(out) = std::process::Command::new(python).args(["-c", script]).output() {
            if out.status.success() {
                roots.extend(String::from_utf8_lossy(&out.stdout).lines().map(PathBuf::from));
                break;
            }
        }
    }
    roots
}

/// The robot of example-robot-data at `relative`, or `None` (the test is skipped) when not installed.
pub fn load(relative: &str, floating: Option<FloatingBase>) -> Option<Model> {
    let path = data_roots().into_iter().map(|r| r.join(ERD).join(relative)).find(|p| p.is_file());
    let Some(path) = path else {
        println!("skipped: {relative} not found (pip install example-robot-data, or set DIFFIK_ROBOT_DATA)");
        return None;
    };
    let options = UrdfOptions { floating_base: floating, ..UrdfOptions::default() };
    Some(Model::from_urdf_file(path, &options).unwrap())
}

pub fn frame(m: &Model, name: &str) -> FrameId {
    m.frame_id(name).unwrap()
}

pub fn pose(m: &Model, q: &[f64], f: FrameId) -> SE3 {
    m.fk_frame(&mut m.data(), q, f).unwrap()
}

/// `q` with the named one-value joints set.
pub fn with_joints(m: &Model, mut q: Vec<f64>, values: &[(&str, f64)]) -> Vec<f64> {
    for (name, v) in values {
        let j = m.joint_id(name).unwrap();
        q[m.idx_q(j).unwrap()] = *v;
    }
    q
}

/// The limits of the one-value joints hold at `q` (within rounding).
pub fn within_limits(m: &Model, q: &[f64]) -> bool {
    m.joints().iter().enumerate().filter(|(_, j)| j.mimic.is_none() && j.kind.is_one_value()).all(|(i, j)| {
        let v = q[m.idx_q(i).unwrap()];
        j.lower - 1e-12 <= v && v <= j.upper + 1e-12
    })
}

/// The free-flyers' quaternion norms' largest distance from one, 0 without one.
pub fn quaternion_defect(m: &Model, q: &[f64]) -> f64 {
    m.joints()
        .iter()
        .enumerate()
        .filter(|(_, j)| j.mimic.is_none() && matches!(j.kind, JointKind::FreeFlyer))
        .map(|(i, _)| {
            let a = m.idx_q(i).unwrap() + 3;
            (q[a..a + 4].iter().map(|x| x * x).sum::<f64>().sqrt() - 1.0).abs()
        })
        .fold(0.0, f64::max)
}
