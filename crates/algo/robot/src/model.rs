//! The Niryo Ned and Ned2 kinematic chains, as in the URDF of
//! `niryo_robot_description` (ned_ros HEAD f5489e4e; domain-facts §3).
//!
//! Each joint is `T_parent_child = Trans(xyz) · Rz(yaw) Ry(pitch) Rx(roll) · Rz(q)`:
//! all joint axes are +z of the child frame.

use f2e_geom::{Se3, So3, Vec3};

/// π as written in the URDF xacro files (`PI = 3.14159265359`); the test
/// vectors depend on it at the 1e-12 level only, but we match it anyway.
#[allow(clippy::approx_constant)] // deliberately the URDF's truncated value
pub const URDF_PI: f64 = 3.14159265359;

/// Which arm. Serialised as in `meta.json` (FORMAT.md): `"niryo-ned"`,
/// `"niryo-ned2"`; [`RobotModel::from_name`] also accepts `ned`/`ned2` in
/// any case.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum RobotModel {
    /// Niryo Ned (One-successor, 2020).
    #[serde(rename = "niryo-ned", alias = "ned", alias = "Ned")]
    Ned,
    /// Niryo Ned2 (2021).
    #[serde(rename = "niryo-ned2", alias = "ned2", alias = "Ned2")]
    Ned2,
}

impl RobotModel {
    /// The canonical name, as in `meta.json`: `"niryo-ned"` or `"niryo-ned2"`.
    pub fn name(&self) -> &'static str {
        match self {
            RobotModel::Ned => "niryo-ned",
            RobotModel::Ned2 => "niryo-ned2",
        }
    }

    /// Parses `niryo-ned`, `niryo_ned`, `ned` (and the same for Ned2), in any case.
    pub fn from_name(name: &str) -> Option<Self> {
        let lower = name.trim().to_ascii_lowercase().replace('_', "-");
        match lower.strip_prefix("niryo-").unwrap_or(&lower) {
            "ned" => Some(RobotModel::Ned),
            "ned2" => Some(RobotModel::Ned2),
            _ => None,
        }
    }
}

impl std::str::FromStr for RobotModel {
    type Err = crate::RobotError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::from_name(s).ok_or_else(|| {
            crate::RobotError::InvalidParameter(format!(
                "unknown robot model {s:?} (expected niryo-ned or niryo-ned2)"
            ))
        })
    }
}

impl std::fmt::Display for RobotModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A link of the chain; `Tool` (`tool_link`, the TCP without tool offset) is
/// what `get_pose` reports and what the workspace calls the flange.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Link {
    /// `base_link` (identity).
    Base,
    /// `shoulder_link`, after joint 1.
    Shoulder,
    /// `arm_link`, after joint 2.
    Arm,
    /// `elbow_link`, after joint 3.
    Elbow,
    /// `forearm_link`, after joint 4.
    Forearm,
    /// `wrist_link`, after joint 5.
    Wrist,
    /// `hand_link`, after joint 6.
    Hand,
    /// `tool_link`, fixed to `hand_link` (the flange / TCP).
    Tool,
}

impl Link {
    /// Number of joints between `base_link` and this link (`Tool` = 6).
    pub fn num_joints(self) -> usize {
        match self {
            Link::Base => 0,
            Link::Shoulder => 1,
            Link::Arm => 2,
            Link::Elbow => 3,
            Link::Forearm => 4,
            Link::Wrist => 5,
            Link::Hand | Link::Tool => 6,
        }
    }
}

/// One URDF joint origin: `xyz` (m) and fixed-axis `rpy` (rad).
#[derive(Clone, Copy, Debug)]
pub(crate) struct JointOrigin {
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
}

impl JointOrigin {
    pub(crate) fn transform(&self) -> Se3 {
        Se3::new(
            So3::from_rpy(self.rpy[0], self.rpy[1], self.rpy[2]),
            Vec3::new(self.xyz[0], self.xyz[1], self.xyz[2]),
        )
    }
}

const H: f64 = URDF_PI / 2.0;

const NED_JOINTS: [JointOrigin; 6] = [
    JointOrigin {
        xyz: [0.0, 0.0, 0.1065],
        rpy: [0.0, 0.0, 0.0],
    },
    JointOrigin {
        xyz: [0.0, 0.0, 0.065],
        rpy: [H, -H, 0.0],
    },
    JointOrigin {
        xyz: [0.221, -0.012, 0.0],
        rpy: [0.0, 0.0, -H],
    },
    JointOrigin {
        xyz: [0.047, 0.0325, 0.0],
        rpy: [0.0, H, 0.0],
    },
    JointOrigin {
        xyz: [0.0, 0.0, 0.188],
        rpy: [URDF_PI, -H, URDF_PI],
    },
    JointOrigin {
        xyz: [0.0197, 0.00925, 0.0],
        rpy: [0.0, H, 0.0],
    },
];
const NED_TOOL: JointOrigin = JointOrigin {
    xyz: [0.0, 0.0, 0.0215],
    rpy: [-H, -H, 0.0],
};
const NED_LIMITS_DEG: [(f64, f64); 6] = [
    (-170.0, 170.0),
    (-109.44, 34.96),
    (-76.78, 89.96),
    (-119.75, 119.75),
    (-110.01, 60.17),
    (-144.96, 144.96),
];
const NED_MAX_VELOCITY: [f64; 6] = [2.2, 2.2, 2.0, 2.0, 2.0, 2.0];

const NED2_JOINTS: [JointOrigin; 6] = [
    JointOrigin {
        xyz: [0.0, 0.0, 0.1013],
        rpy: [0.0, 0.0, 0.0],
    },
    JointOrigin {
        xyz: [0.0, 0.0, 0.065],
        rpy: [H, 0.0, 0.0],
    },
    JointOrigin {
        xyz: [0.012, 0.221, 0.0],
        rpy: [0.0, 0.0, H],
    },
    JointOrigin {
        xyz: [0.0325, -0.065, 0.0],
        rpy: [H, 0.0, 0.0],
    },
    JointOrigin {
        xyz: [0.0, 0.0, 0.17],
        rpy: [-H, 0.0, 0.0],
    },
    JointOrigin {
        xyz: [0.00925, -0.0197, 0.0],
        rpy: [H, 0.0, 0.0],
    },
];
const NED2_TOOL: JointOrigin = JointOrigin {
    xyz: [0.0, 0.0, 0.0285],
    rpy: [URDF_PI, -H, 0.0],
};
const NED2_LIMITS_DEG: [(f64, f64); 6] = [
    (-171.88, 171.88),
    (-105.0, 34.96),
    (-76.78, 89.96),
    (-119.75, 119.75),
    (-110.01, 110.17),
    (-144.96, 144.96),
];

/// The chain's fixed transforms, built once per model: the six joint origins
/// (`parent_from_child` at q = 0) and `hand_from_tool`.
struct Chain {
    joints: [Se3; 6],
    hand_from_tool: Se3,
}

fn build_chain(joints: &[JointOrigin; 6], tool: &JointOrigin) -> Chain {
    Chain {
        joints: joints.map(|j| j.transform()),
        hand_from_tool: tool.transform(),
    }
}

static NED_CHAIN: std::sync::OnceLock<Chain> = std::sync::OnceLock::new();
static NED2_CHAIN: std::sync::OnceLock<Chain> = std::sync::OnceLock::new();

impl RobotModel {
    fn chain(&self) -> &'static Chain {
        match self {
            RobotModel::Ned => NED_CHAIN.get_or_init(|| build_chain(&NED_JOINTS, &NED_TOOL)),
            RobotModel::Ned2 => NED2_CHAIN.get_or_init(|| build_chain(&NED2_JOINTS, &NED2_TOOL)),
        }
    }

    /// `parent_from_child` of each joint at zero angle (URDF joint origins).
    pub(crate) fn joint_origins(&self) -> &'static [Se3; 6] {
        &self.chain().joints
    }

    /// `hand_link → tool_link` (the fixed `hand_tool_joint`).
    pub fn hand_from_tool(&self) -> Se3 {
        self.chain().hand_from_tool
    }

    /// Joint limits `(lower, upper)` in rad (URDF, safety margin 0).
    pub fn joint_limits_rad(&self) -> [(f64, f64); 6] {
        let deg = match self {
            RobotModel::Ned => NED_LIMITS_DEG,
            RobotModel::Ned2 => NED2_LIMITS_DEG,
        };
        deg.map(|(lo, hi)| (lo.to_radians(), hi.to_radians()))
    }

    /// Maximum joint speeds, rad/s (the Ned URDF values; used for both models).
    pub fn max_joint_velocity_radps(&self) -> [f64; 6] {
        NED_MAX_VELOCITY
    }

    /// Whether every joint is finite and within its limits.
    pub fn within_limits(&self, q: &[f64; 6]) -> bool {
        self.joint_limits_rad()
            .iter()
            .zip(q)
            .all(|(&(lo, hi), &x)| x.is_finite() && x >= lo && x <= hi)
    }

    /// `q` clamped into the joint limits.
    pub fn clamp_to_limits(&self, q: &[f64; 6]) -> [f64; 6] {
        let limits = self.joint_limits_rad();
        std::array::from_fn(|k| q[k].clamp(limits[k].0, limits[k].1))
    }

    /// The home ("sleep") joints `[0, 0.5, −1.25, 0, 0, 0]` rad, the same for
    /// both models.
    pub fn home_rad() -> [f64; 6] {
        [0.0, 0.5, -1.25, 0.0, 0.0, 0.0]
    }
}
