//! The planned sweep, checked through the arm's forward kinematics: every
//! waypoint inside the joint limits, consecutive waypoints close in joint
//! space (one IK branch), and the camera at the planned distance from the
//! ear centre, looking at it, along the whole arc.
#![allow(clippy::unwrap_used)]

use f2e_geom::{Se3, So3, Vec3};
use f2e_niryo::{ScanTrajectoryConfig, SweepPlanConfig, plan_sweep};
use f2e_robot::RobotModel;

/// What FK says about a plan: (largest distance error m, largest look-at
/// error rad, largest joint step rad, swept angle rad).
fn check_through_fk(config: &SweepPlanConfig, waypoints: &[[f64; 6]]) -> (f64, f64, f64, f64) {
    let model = RobotModel::from_name(&config.robot_model).unwrap();
    // The mount, built here from the config's numbers (not the planner's).
    let tool_from_camera = Se3::new(
        So3::exp(&Vec3::from(config.camera_in_tool_rotvec_rad)),
        Vec3::from(config.camera_in_tool_m),
    );
    let ear = Vec3::from(config.ear_centre_in_base_m);
    let mut worst_distance: f64 = 0.0;
    let mut worst_look: f64 = 0.0;
    let mut worst_step: f64 = 0.0;
    let mut dirs = Vec::new();
    for (k, q) in waypoints.iter().enumerate() {
        assert!(
            model.within_limits(q),
            "waypoint {k} {q:?} outside the limits"
        );
        let camera = model.base_from_tool(q) * tool_from_camera;
        let to_ear = ear - camera.translation;
        worst_distance = worst_distance.max((to_ear.norm() - config.distance_m).abs());
        let axis = camera.rotation * Vec3::z();
        worst_look = worst_look.max(axis.angle(&to_ear));
        dirs.push(-to_ear.normalize());
        if k > 0 {
            let step = q
                .iter()
                .zip(&waypoints[k - 1])
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            worst_step = worst_step.max(step);
        }
    }
    let swept = dirs[0].angle(&dirs[dirs.len() - 1]);
    (worst_distance, worst_look, worst_step, swept)
}

#[test]
fn the_default_sweep_is_continuous_within_limits_and_looks_at_the_ear() {
    let trajectory = ScanTrajectoryConfig::default();
    let waypoints = trajectory.waypoints().unwrap();
    assert_eq!(waypoints.len(), 121);
    let (distance, look, step, swept) = check_through_fk(&trajectory.sweep, &waypoints);
    eprintln!(
        "default sweep: distance error {:.2e} m, look-at error {:.2e}°, largest joint step {:.4} rad, swept {:.3}°",
        distance,
        look.to_degrees(),
        step,
        swept.to_degrees()
    );
    assert!(
        distance < 1e-3,
        "camera {:.3} mm off the distance",
        distance * 1e3
    );
    assert!(
        look < 1f64.to_radians(),
        "camera looks {:.3}° off the ear",
        look.to_degrees()
    );
    // 130° over 120 steps is 1.08° of arc a step; one branch moves no joint
    // by more than a few degrees for that.
    assert!(step < 0.1, "a joint steps {step:.3} rad between waypoints");
    assert!(
        (swept.to_degrees() - 130.0).abs() < 0.5,
        "swept {:.2}°",
        swept.to_degrees()
    );
    // The planner's own report agrees.
    let plan = plan_sweep(&trajectory.sweep, 121).unwrap();
    assert_eq!(plan.waypoints_rad, waypoints);
    assert!(plan.max_position_error_m < 1e-5 && plan.min_limit_margin_rad > 0.0);
    eprintln!(
        "planner: max position error {:.2e} m, max axis error {:.2e} rad, max joint jump {:.4} rad, min limit margin {:.3} rad",
        plan.max_position_error_m,
        plan.max_axis_error_rad,
        plan.max_joint_jump_rad,
        plan.min_limit_margin_rad
    );
}

#[test]
fn arcs_of_125_to_140_degrees_at_22_to_24_cm_plan_on_both_arms() {
    for (model, arc, distance) in [
        ("ned", 125.0, 0.22),
        ("ned", 140.0, 0.24),
        ("ned", 140.0, 0.22),
        ("ned2", 130.0, 0.23),
    ] {
        let config = SweepPlanConfig {
            robot_model: model.into(),
            arc_deg: arc,
            distance_m: distance,
            ..Default::default()
        };
        let plan = plan_sweep(&config, 41)
            .unwrap_or_else(|e| panic!("{model} {arc}° at {distance} m: {e}"));
        assert_eq!(plan.waypoints_rad.len(), 41);
        let (d, look, _, swept) = check_through_fk(&config, &plan.waypoints_rad);
        assert!(
            d < 1e-3 && look < 1f64.to_radians(),
            "{model} {arc}°: {d} m, {look} rad"
        );
        assert!((swept.to_degrees() - arc).abs() < 0.5);
        // Between waypoints 3.5° apart the solved poses in between kept the
        // path continuous too.
        assert!(
            plan.max_joint_jump_rad < 0.1,
            "{model} {arc}°: {}",
            plan.max_joint_jump_rad
        );
    }
}

#[test]
fn an_unreachable_arc_is_refused_with_the_reason() {
    let config = SweepPlanConfig {
        ear_centre_in_base_m: [0.9, 0.0, 0.3],
        ..Default::default()
    };
    let e = plan_sweep(&config, 11).unwrap_err().to_string();
    assert!(
        e.contains("no continuous joint path") && e.contains("not reached"),
        "{e}"
    );
    let config = SweepPlanConfig {
        arc_axis_in_base: [1.0, 0.0, 0.0],
        ..Default::default()
    };
    assert!(plan_sweep(&config, 11).is_err());
    assert!(plan_sweep(&SweepPlanConfig::default(), 1).is_err());
}
