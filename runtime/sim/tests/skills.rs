//! The skills driven directly (start, then poll once per tick until done) in the default
//! lab: navigation, pick and place, battery, search, dock, shutdown; each named scenario's
//! disturbance; determinism of the whole state under a seed.

use policyc_ir::model::EntityId;
use policyc_runtime::skill::{Status, World};
use policyc_sim::{run_skill, Lab, Scenario, SimWorld, POSITION_TOLERANCE};

/// Every object of the lab, bound in this order.
const NAMES: &[&str] = &[
    "cube",
    "delivery",
    "fetch_table1",
    "fetch_table2",
    "fetch_table3",
    "fetch_table4",
    "fetch_table5",
    "recharge_station",
    "inspection_table",
    "cube2",
    "cube3",
    "cube4",
    "cube5",
];

struct Lab1 {
    world: SimWorld,
    ids: Vec<EntityId>,
}

impl Lab1 {
    fn new(scenario: &str, seed: u64) -> Lab1 {
        let lab = Lab::default_lab().expect("lab");
        // The fixed set-up: the tests drive skills from known poses.
        let scenario = Scenario::named(scenario).expect("scenario").fixed();
        let mut world = SimWorld::new(lab, &scenario, seed).expect("world");
        let ids = world.bind_names(NAMES).expect("names");
        Lab1 { world, ids }
    }

    fn id(&self, name: &str) -> EntityId {
        self.ids[NAMES.iter().position(|n| *n == name).expect("a bound name")]
    }

    fn run(&mut self, skill: &str, args: &[&str]) -> (Status, Option<String>) {
        let ids: Vec<EntityId> = args.iter().map(|a| self.id(a)).collect();
        run_skill(&mut self.world, skill, &ids, 200.0)
    }

    fn holds(&self, condition: &str, args: &[&str]) -> bool {
        let ids: Vec<EntityId> = args.iter().map(|a| self.id(a)).collect();
        let check = self.world.maybe_condition(condition).expect("implemented");
        check(&self.world, &ids)
    }

    fn wait(&mut self, seconds: f64) {
        let until = self.world.time() + seconds;
        while self.world.time() < until - 1e-9 {
            self.world.advance();
        }
    }

    /// Fetch `cube` to the delivery station, asserting every step.
    fn deliver(&mut self, cube: &str) {
        assert_eq!(self.run("MoveTo", &[cube]), (Status::Success, None), "MoveTo({cube})");
        assert_eq!(self.run("Pick", &[cube]), (Status::Success, None), "Pick({cube})");
        assert_eq!(self.run("MoveTo", &["delivery"]), (Status::Success, None), "MoveTo(delivery)");
        assert_eq!(
            self.run("Place", &[cube, "delivery"]),
            (Status::Success, None),
            "Place({cube}, delivery)"
        );
    }
}

const OK: (Status, Option<String>) = (Status::Success, None);

#[test]
fn move_to_reaches_every_table_and_station() {
    let mut lab = Lab1::new("nominal", 0);
    for target in [
        "fetch_table1",
        "fetch_table2",
        "fetch_table3",
        "fetch_table4",
        "fetch_table5",
        "delivery",
        "recharge_station",
        "inspection_table",
    ] {
        assert!(!lab.holds("RobotAt", &[target]), "not at {target} before");
        let started = lab.world.time();
        assert_eq!(lab.run("MoveTo", &[target]), OK, "MoveTo({target})");
        assert!(lab.holds("RobotAt", &[target]), "RobotAt({target}) after");
        assert!(lab.world.time() - started > 1.0, "driving to {target} takes time");
        // RobotAt is exclusive in practice: at one place at a time.
        let elsewhere = if target == "delivery" { "fetch_table1" } else { "delivery" };
        assert!(!lab.holds("RobotAt", &[elsewhere]));
    }
    let stats = lab.world.stats();
    assert!(stats.distance_driven > 30.0, "{stats:?}");
    assert!(stats.battery_final < 1.0, "driving drains the battery");
}

#[test]
fn paths_go_around_the_partition() {
    let mut lab = Lab1::new("nominal", 0);
    assert_eq!(lab.run("MoveTo", &["delivery"]), OK);
    let partition = lab.world.lab().spec.walls[0].footprint;
    for sample in &lab.world.recorder().path {
        let p = nalgebra::Vector2::new(sample.x, sample.y);
        assert!(
            partition.distance(p) >= policyc_sim::nav::ROBOT_RADIUS - 1e-6,
            "the base hits the partition at {p:?}"
        );
    }
    // The straight line is 2.55 m; around the partition's end it is longer.
    assert!(lab.world.stats().distance_driven > 3.0, "{:?}", lab.world.stats());
}

#[test]
fn safe_move_to_is_slower() {
    let mut fast = Lab1::new("nominal", 0);
    let mut slow = Lab1::new("nominal", 0);
    assert_eq!(fast.run("MoveTo", &["fetch_table3"]), OK);
    assert_eq!(slow.run("SafeMoveTo", &["fetch_table3"]), OK);
    assert!(slow.holds("RobotAt", &["fetch_table3"]));
    assert!(slow.world.time() > fast.world.time() * 1.8, "{} vs {}", slow.world.time(), fast.world.time());
}

#[test]
fn pick_then_place_delivers_the_cube() {
    let mut lab = Lab1::new("nominal", 0);
    assert!(lab.holds("ObjectAt", &["cube", "fetch_table1"]), "the cube starts on fetch_table1");
    assert!(!lab.holds("RobotAt", &["cube"]));
    assert_eq!(lab.run("MoveTo", &["cube"]), OK);
    assert!(lab.holds("RobotAt", &["cube"]));
    assert!(lab.holds("RobotAt", &["fetch_table1"]), "the cube's pose is at its table");
    assert_eq!(lab.run("Pick", &["cube"]), OK);
    assert!(lab.holds("InHand", &["cube"]));
    assert!(!lab.holds("ArmTucked", &[]), "Pick leaves the arm out (del ArmTucked)");
    assert!(!lab.holds("ObjectAt", &["cube", "fetch_table1"]));
    assert_eq!(lab.run("MoveTo", &["delivery"]), OK);
    assert!(lab.holds("InHand", &["cube"]), "the cube rides along");
    let gripper = lab.world.gripper_position();
    let cube = lab.world.cube_position(0);
    assert!((gripper[0] - cube[0]).abs() < 1e-3 && (gripper[1] - cube[1]).abs() < 1e-3);
    assert_eq!(lab.run("Place", &["cube", "delivery"]), OK);
    assert!(!lab.holds("InHand", &["cube"]));
    assert!(lab.holds("ObjectAt", &["cube", "delivery"]), "ObjectAt after settling");
    assert!(!lab.holds("ObjectAt", &["cube", "fetch_table1"]));
    let [_, _, z] = lab.world.cube_position(0);
    assert!((z - 0.625).abs() < 0.005, "the cube rests on the 0.6 m station top, z = {z}");
    // Physics settles it from there: ObjectAt holds at every tick, with no flicker.
    for _ in 0..30 {
        lab.world.advance();
        assert!(lab.holds("ObjectAt", &["cube", "delivery"]), "at {:.1} s", lab.world.time());
    }
    assert!(lab.world.stats().physics_steps > 0, "the release was simulated");
    let [_, _, settled] = lab.world.cube_position(0);
    assert!((settled - 0.625).abs() < 0.002, "settled on the top, z = {settled}");
}

#[test]
fn all_five_cubes_fit_on_the_delivery_station() {
    let mut lab = Lab1::new("nominal", 0);
    for cube in ["cube", "cube2", "cube3", "cube4", "cube5"] {
        lab.deliver(cube);
    }
    for cube in ["cube", "cube2", "cube3", "cube4", "cube5"] {
        assert!(lab.holds("ObjectAt", &[cube, "delivery"]), "{cube} still at delivery");
    }
}

#[test]
fn pick_out_of_reach_fails_with_a_reason() {
    let mut lab = Lab1::new("nominal", 0);
    assert_eq!(lab.run("Pick", &["cube"]), (Status::Failure, Some("out of reach".to_string())));
    assert_eq!(lab.run("MoveTo", &["cube2"]), OK);
    assert_eq!(
        lab.run("Pick", &["cube"]),
        (Status::Failure, Some("out of reach".to_string())),
        "wrong table"
    );
    assert_eq!(
        lab.run("Place", &["cube2", "delivery"]),
        (Status::Failure, Some("not holding `cube2`".to_string()))
    );
    assert_eq!(
        lab.run("Pick", &["delivery"]),
        (Status::Failure, Some("`delivery` is not a cube".to_string()))
    );
}

#[test]
fn tuck_arm_tucks_and_place_keeps_it() {
    let mut lab = Lab1::new("nominal", 0);
    assert!(lab.holds("ArmTucked", &[]), "the robot starts tucked");
    assert_eq!(lab.run("MoveTo", &["cube"]), OK);
    assert_eq!(lab.run("Pick", &["cube"]), OK);
    assert!(!lab.holds("ArmTucked", &[]));
    assert_eq!(lab.run("TuckArm", &[]), OK);
    assert!(lab.holds("ArmTucked", &[]) && lab.holds("InHand", &["cube"]));
    assert_eq!(lab.run("MoveTo", &["delivery"]), OK);
    assert_eq!(lab.run("Place", &["cube", "delivery"]), OK);
    lab.wait(2.0);
    assert!(lab.holds("ArmTucked", &[]), "Place puts the arm back as it was");
}

#[test]
fn battery_drains_and_recharge_refills() {
    let mut lab = Lab1::new("nominal", 0);
    let full = lab.world.battery();
    lab.wait(60.0);
    let idle = lab.world.battery();
    assert!(idle < full, "time drains the battery");
    assert_eq!(lab.run("MoveTo", &["fetch_table3"]), OK);
    let driven = lab.world.battery();
    assert!(idle - driven > 0.004, "driving drains more than idling: {idle} → {driven}");
    assert!(lab.holds("BatteryOk", &[]));

    // Drain below 20 % by waiting (idle drain only).
    let mut guard = 0;
    while lab.holds("BatteryOk", &[]) && guard < 100_000 {
        lab.world.advance();
        guard += 1;
    }
    assert!(!lab.holds("BatteryOk", &[]));
    assert!(lab.world.battery() < 0.2 && lab.world.battery() > 0.19);
    let before = lab.world.time();
    assert_eq!(lab.run("Recharge", &[]), OK);
    assert!(lab.holds("BatteryOk", &[]));
    assert!((lab.world.battery() - 1.0).abs() < 1e-9);
    assert!(lab.holds("RobotAt", &["recharge_station"]));
    assert!(lab.world.time() - before > 16.0, "refilling takes time");
    assert_eq!(lab.world.stats().recharges, 1);
}

#[test]
fn search_finds_a_marker_with_the_camera() {
    let mut lab = Lab1::new("nominal", 0);
    for cube in ["cube", "cube2", "cube3", "cube4", "cube5"] {
        assert!(!lab.holds("Found", &[cube]));
    }
    assert_eq!(lab.run("Search", &["cube4"]), OK);
    assert!(lab.holds("Found", &["cube4"]));
    lab.wait(3.0);
    assert!(lab.holds("ArmTucked", &[]), "the arm is back as it was");
    let seen = lab.world.recorder().events.iter().filter(|e| e.text.starts_with("marker of")).count();
    assert!(seen >= 1);
    // Found before: Search succeeds at once.
    let t = lab.world.time();
    assert_eq!(lab.run("Search", &["cube4"]), OK);
    assert!(lab.world.time() - t < 0.11);
}

#[test]
fn search_only_sees_markers_in_the_cameras_view() {
    let mut lab = Lab1::new("nominal", 0);
    // From fetch_table1's working pose, looking at it, cube5 (behind, on the left) is not seen.
    assert_eq!(lab.run("MoveTo", &["fetch_table1"]), OK);
    assert_eq!(lab.run("Search", &["cube"]), OK, "the first viewpoint is fetch_table1's");
    assert!(!lab.holds("Found", &["cube4"]), "cube4 is across the room, out of view");
}

#[test]
fn dock_docks_at_the_inspection_table_and_moving_undocks() {
    let mut lab = Lab1::new("nominal", 0);
    assert!(!lab.holds("Docked", &[]));
    assert_eq!(lab.run("Dock", &[]), OK);
    assert!(lab.holds("Docked", &[]));
    assert!(lab.holds("RobotAt", &["inspection_table"]));
    assert_eq!(lab.run("MoveTo", &["delivery"]), OK, "leaving the dock from close to the table");
    assert!(!lab.holds("Docked", &[]));
}

#[test]
fn move_to_fails_when_the_target_is_blocked_then_succeeds_once_it_clears() {
    // nav-blocked (fixed): an obstacle stands on the goal from 1 s to 15 s. MoveTo waits for
    // it with bounded patience (10 s), fails, and the next MoveTo waits again and arrives.
    let mut lab = Lab1::new("nav-blocked", 0);
    let (status, reason) = lab.run("MoveTo", &["cube"]);
    assert_eq!(status, Status::Failure);
    assert_eq!(reason.as_deref(), Some("path blocked: the goal stayed occupied for 10 s"));
    assert!(!lab.holds("RobotAt", &["cube"]));
    let t = lab.world.time();
    assert!((11.0..12.0).contains(&t), "it failed once the patience ran out, at {t} s");
    assert_eq!(lab.run("MoveTo", &["cube"]), OK, "the obstacle left while it waited");
    assert!(lab.world.time() >= 15.0, "it arrived after the obstacle left: {}", lab.world.time());
    assert!(lab.holds("RobotAt", &["cube"]));
}

#[test]
fn block_target_picks_the_nth_move() {
    // A scenario blocking the second move's target leaves the first one alone.
    let source =
        "randomize = false\n[[disturbance]]\nkind = \"block-target\"\nnth_move = 2\ndelay = 0.0\nduration = 30.0\n";
    let scenario = Scenario::from_toml(source, "second.toml").expect("valid");
    let mut world = SimWorld::new(Lab::default_lab().expect("lab"), &scenario, 0).expect("world");
    let ids = world.bind_names(&["fetch_table2", "fetch_table3"]).expect("names");
    assert_eq!(run_skill(&mut world, "MoveTo", &ids[..1], 100.0), OK);
    let (status, reason) = run_skill(&mut world, "MoveTo", &ids[1..], 100.0);
    assert_eq!(
        (status, reason.as_deref()),
        (Status::Failure, Some("path blocked: the goal stayed occupied for 10 s"))
    );
}

#[test]
fn grasp_failure_makes_the_first_pick_slip() {
    let mut lab = Lab1::new("grasp-failure", 0);
    assert_eq!(lab.run("MoveTo", &["cube"]), OK);
    assert_eq!(lab.run("Pick", &["cube"]), (Status::Failure, Some("grasp slipped".to_string())));
    assert!(!lab.holds("InHand", &["cube"]));
    assert!(lab.holds("ObjectAt", &["cube", "fetch_table1"]), "the cube stays on the table");
    assert_eq!(lab.run("Pick", &["cube"]), OK, "the second grasp holds");
    assert_eq!(lab.world.stats().grasp_failures, 1);
}

#[test]
fn cube_dropped_slips_in_transport_and_can_be_picked_from_the_floor() {
    let mut lab = Lab1::new("cube-dropped", 0);
    assert_eq!(lab.run("MoveTo", &["cube"]), OK);
    assert_eq!(lab.run("Pick", &["cube"]), OK);
    // Drive towards delivery: after a metre the cube slips.
    let ids = vec![lab.id("delivery")];
    let mut move_to = lab.world.maybe_skill("MoveTo").expect("MoveTo");
    move_to.start(&mut lab.world, &ids);
    let mut guard = 0;
    while lab.holds("InHand", &["cube"]) && guard < 1000 {
        assert_eq!(move_to.poll(&mut lab.world), Status::Running);
        lab.world.advance();
        guard += 1;
    }
    move_to.cancel(&mut lab.world);
    assert!(!lab.holds("InHand", &["cube"]), "the cube slipped");
    assert!(lab.world.stats().distance_driven >= 1.0);
    lab.wait(2.0);
    let [_, _, z] = lab.world.cube_position(0);
    assert!(z < 0.05, "the cube fell to the floor, z = {z}");
    assert!(!lab.holds("RobotAt", &["cube"]));
    assert_eq!(lab.run("MoveTo", &["cube"]), OK);
    assert!(lab.holds("RobotAt", &["cube"]));
    assert_eq!(lab.run("Pick", &["cube"]), OK, "picked from the floor");
    assert_eq!(lab.run("MoveTo", &["delivery"]), OK, "the second carry does not drop it");
    assert_eq!(lab.run("Place", &["cube", "delivery"]), OK);
    assert!(lab.holds("ObjectAt", &["cube", "delivery"]));
    assert_eq!(lab.world.stats().drops, 1);
}

#[test]
fn battery_drain_drops_the_level_in_transport() {
    let mut lab = Lab1::new("battery-drain", 0);
    assert_eq!(lab.run("MoveTo", &["cube"]), OK);
    assert_eq!(lab.run("Pick", &["cube"]), OK);
    assert!(lab.holds("BatteryOk", &[]));
    assert_eq!(lab.run("MoveTo", &["delivery"]), OK);
    assert!(!lab.holds("BatteryOk", &[]), "the level dropped while carrying");
    assert!(lab.world.battery() < 0.16);
    assert_eq!(lab.run("Recharge", &[]), OK);
    assert!(lab.holds("BatteryOk", &[]) && lab.holds("InHand", &["cube"]));
}

#[test]
fn cube_moved_after_done_puts_the_cube_back_on_a_table() {
    let mut lab = Lab1::new("cube-moved-after-done", 0);
    lab.deliver("cube");
    assert!(lab.holds("ObjectAt", &["cube", "delivery"]));
    lab.wait(4.0);
    assert!(!lab.holds("ObjectAt", &["cube", "delivery"]), "a person took it");
    lab.wait(1.0);
    assert!(lab.holds("ObjectAt", &["cube", "fetch_table2"]), "and put it on fetch_table2");
    lab.deliver("cube");
    lab.wait(10.0);
    assert!(lab.holds("ObjectAt", &["cube", "delivery"]), "the person moves it once");
}

#[test]
fn emergency_makes_safe_false_until_the_robot_shuts_down() {
    let mut lab = Lab1::new("emergency", 0);
    assert!(lab.holds("Safe", &[]));
    lab.wait(6.0);
    assert!(!lab.holds("Safe", &[]), "the emergency stop is pressed at 6 s");
    assert_eq!(lab.run("ShutDown", &[]), OK);
    assert!(lab.holds("Safe", &[]), "shut down is safe");
    // While the stop stays pressed, the robot does not move.
    let before = lab.world.robot_pose();
    let ids = vec![lab.id("delivery")];
    let mut move_to = lab.world.maybe_skill("MoveTo").expect("MoveTo");
    move_to.start(&mut lab.world, &ids);
    for _ in 0..30 {
        assert_eq!(move_to.poll(&mut lab.world), Status::Running);
        lab.world.advance();
    }
    assert_eq!(lab.world.robot_pose(), before, "halted while shut down");
    // Released at 14 s: the robot powers up and the MoveTo finishes.
    let mut status = Status::Running;
    for _ in 0..1000 {
        status = move_to.poll(&mut lab.world);
        if status != Status::Running {
            break;
        }
        lab.world.advance();
    }
    assert_eq!(status, Status::Success);
    assert!(lab.holds("Safe", &[]) && lab.holds("RobotAt", &["delivery"]));
}

#[test]
fn seeded_faults_depend_on_the_seed_only() {
    let outcomes = |seed: u64| {
        let mut lab = Lab1::new("random-faults", seed);
        let mut log = Vec::new();
        for _ in 0..6 {
            assert_eq!(lab.run("MoveTo", &["cube"]), OK);
            log.push(lab.run("Pick", &["cube"]).0);
            if lab.holds("InHand", &["cube"]) {
                assert_eq!(lab.run("MoveTo", &["fetch_table1"]), OK);
                let _ = lab.run("Place", &["cube", "fetch_table1"]);
                lab.wait(1.0);
            }
        }
        (log, lab.world.state_digest())
    };
    assert_eq!(outcomes(11), outcomes(11));
    let differs = (1..8).any(|seed| outcomes(seed).0 != outcomes(seed + 100).0);
    assert!(differs, "different seeds give different fault patterns");
}

#[test]
fn the_same_seed_gives_the_same_state_after_every_tick() {
    let trace = |seed: u64| {
        let mut lab = Lab1::new("cube-dropped", seed);
        let mut digests = Vec::new();
        for (skill, args) in [
            ("MoveTo", vec!["cube"]),
            ("Pick", vec!["cube"]),
            ("MoveTo", vec!["delivery"]),
            ("MoveTo", vec!["cube"]),
            ("Pick", vec!["cube"]),
            ("MoveTo", vec!["delivery"]),
            ("Place", vec!["cube", "delivery"]),
        ] {
            let ids: Vec<EntityId> = args.iter().map(|a| lab.id(a)).collect();
            let mut s = lab.world.maybe_skill(skill).expect("skill");
            s.start(&mut lab.world, &ids);
            for _ in 0..2000 {
                let status = s.poll(&mut lab.world);
                digests.push(lab.world.state_digest());
                if status != Status::Running {
                    break;
                }
                lab.world.advance();
            }
        }
        digests
    };
    let first = trace(5);
    assert!(first.len() > 100);
    assert_eq!(first, trace(5));
}

#[test]
fn robot_at_has_a_tolerance() {
    let mut lab = Lab1::new("nominal", 0);
    assert_eq!(lab.run("MoveTo", &["fetch_table2"]), OK);
    let pose = lab.world.robot_pose();
    let target =
        lab.world.target_pose(lab.world.maybe_object("fetch_table2").expect("object")).expect("pose");
    assert!((pose.position() - target.position()).norm() < POSITION_TOLERANCE);
}

#[test]
fn the_plot_shows_the_room_and_the_path() {
    let mut lab = Lab1::new("grasp-failure", 0);
    assert_eq!(lab.run("MoveTo", &["cube2"]), OK);
    assert_eq!(lab.run("Pick", &["cube2"]).0, Status::Failure);
    lab.deliver("cube2");
    let svg = policyc_sim::plot::render_svg(&lab.world, "grasp-failure").expect("drawn");
    assert!(svg.starts_with("<svg"));
    for text in [
        "fetch_table1",
        "delivery",
        "recharge_station",
        "inspection_table",
        "MoveTo",
        "Pick",
        "grasp of `cube2` slipped",
    ] {
        assert!(svg.contains(text), "the plot mentions {text}");
    }
    assert!(svg.contains("#1F77B4"), "the MoveTo colour is on the path");
}

#[test]
fn the_map_is_the_plot_s_room_with_no_run_and_says_where_it_puts_the_world() {
    let lab = policyc_sim::Lab::default_lab().expect("lab");
    let (svg, width, height, projection) = policyc_sim::plot::map_svg(&lab).expect("drawn");
    assert!(svg.starts_with("<svg") && svg.contains(&format!("width=\"{width}\"")));
    for text in ["fetch_table1", "delivery", "recharge_station", "inspection_table"] {
        assert!(svg.contains(text), "the map names {text}");
    }
    assert!(!svg.contains("#1F77B4"), "no path");
    // The room's centre is the map's centre.
    assert!((projection.origin[0] - f64::from(width) / 2.0).abs() < 1.0);
    assert!((projection.origin[1] - f64::from(height) / 2.0).abs() < 1.0);
    assert_eq!(projection.scale, 80.0);
}
