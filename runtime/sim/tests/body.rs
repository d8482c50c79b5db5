//! The robot's body in the world: a person on the straight path makes MoveTo drive around it
//! (farther than the straight line, re-planned when the person appears), a person walking
//! the named `person-crossing` scenario does not stop the policy, and an occupied goal is
//! waited for with bounded patience instead of failing at once.

use policyc_runtime::skill::{Status, World};
use policyc_sim::{run_skill, Lab, Scenario, SimWorld};

/// The fixed set-up (robot at (0, 0) facing +y) under `scenario_toml`.
fn world(scenario_toml: &str) -> SimWorld {
    let lab = Lab::default_lab().expect("lab");
    let scenario = Scenario::from_toml(scenario_toml, "test.toml").expect("scenario parses");
    assert!(!scenario.randomize);
    SimWorld::new(lab, &scenario, 0).expect("world")
}

/// The straight line from the start (0, 0) to where the robot works at fetch_table2.
const STRAIGHT: f64 = 2.45;

#[test]
fn without_a_body_in_the_way_move_to_drives_the_straight_line() {
    let mut w = world("randomize = false\n");
    let ids = w.bind_names(&["fetch_table2"]).expect("bind");
    let (status, reason) = run_skill(&mut w, "MoveTo", &ids, 60.0);
    assert_eq!(status, Status::Success, "{reason:?}");
    let driven = w.stats().distance_driven;
    assert!((driven - STRAIGHT).abs() < 0.05, "driven {driven}");
}

#[test]
fn a_person_standing_on_the_straight_path_forces_a_detour() {
    // The person appears in the first tick, after MoveTo has planned the straight line: the
    // drive re-plans around it.
    let mut w = world(
        "randomize = false\n[[disturbance]]\nkind = \"person\"\nat = 0.0\nspeed = 0.001\n\
         path = [[0.0, 1.2], [0.0, 1.21]]\n",
    );
    let ids = w.bind_names(&["fetch_table2"]).expect("bind");
    let (status, reason) = run_skill(&mut w, "MoveTo", &ids, 60.0);
    assert_eq!(status, Status::Success, "{reason:?}");
    let driven = w.stats().distance_driven;
    assert!(driven > STRAIGHT + 0.2, "a detour: driven {driven} vs straight {STRAIGHT}");
    assert_eq!(w.person_positions().len(), 1, "the person is still there");
    // The robot never came closer to the person than its body allows.
    let person = w.person_positions()[0];
    let closest = w
        .recorder()
        .path
        .iter()
        .map(|s| ((s.x - person.x).powi(2) + (s.y - person.y).powi(2)).sqrt())
        .fold(f64::INFINITY, f64::min);
    assert!(closest > policyc_sim::world::BASE_RADIUS + 0.25, "closest approach {closest}");
}

#[test]
fn an_occupied_goal_is_waited_for_and_reached_when_it_clears() {
    // An obstacle stands on the goal from 1 s to 5 s: MoveTo waits instead of failing.
    let mut w =
        world("randomize = false\n[[disturbance]]\nkind = \"block-target\"\ndelay = 1.0\nduration = 4.0\n");
    let ids = w.bind_names(&["delivery"]).expect("bind");
    let (status, reason) = run_skill(&mut w, "MoveTo", &ids, 60.0);
    assert_eq!(status, Status::Success, "{reason:?}");
    assert!(w.time() > 5.0, "it waited for the obstacle to leave: {}", w.time());
    let texts: Vec<&str> = w.recorder().events.iter().map(|e| e.text.as_str()).collect();
    assert!(texts.iter().any(|t| t.contains("the goal is occupied; waiting")), "{texts:?}");
}

#[test]
fn a_goal_occupied_longer_than_the_patience_fails_with_a_reason_after_the_patience() {
    let mut w =
        world("randomize = false\n[[disturbance]]\nkind = \"block-target\"\ndelay = 1.0\nduration = 60.0\n");
    let ids = w.bind_names(&["delivery"]).expect("bind");
    let (status, reason) = run_skill(&mut w, "MoveTo", &ids, 60.0);
    assert_eq!(status, Status::Failure);
    assert_eq!(reason.as_deref(), Some("path blocked: the goal stayed occupied for 10 s"));
    let t = w.time();
    assert!((10.9..12.0).contains(&t), "failed after the patience, at {t} s");
}

#[test]
fn the_person_crossing_scenario_walks_a_seeded_path_and_leaves() {
    let lab = Lab::default_lab().expect("lab");
    let scenario = Scenario::named("person-crossing").expect("named");
    let mut starts = std::collections::BTreeSet::new();
    for seed in 0..4 {
        let mut w = SimWorld::new(lab.clone(), &scenario, seed).expect("world");
        let mut seen = None;
        // Bounded: the walk there and back takes well under two minutes.
        for _ in 0..1200 {
            w.advance();
            if let (None, Some(p)) = (seen, w.person_positions().first()) {
                seen = Some((p.x, p.y));
            }
        }
        let (x, y) = seen.expect("the person appeared");
        starts.insert(((x * 100.0) as i64, (y * 100.0) as i64));
        assert!(w.person_positions().is_empty(), "seed {seed}: the person left");
        assert!(!w.disturbances_pending(), "seed {seed}");
    }
    assert_eq!(starts.len(), 4, "each seed its own path: {starts:?}");
}

/// `nav-blocked` with seed 608 put the obstacle on the goal of the first MoveTo after the
/// robot had arrived there: the robot stood inside it, every plan failed at once with "path
/// blocked", and the BT restarted MoveTo(delivery) on each of 173 ticks. A way blocked by an
/// obstacle is waited for like an occupied goal: the next MoveTo runs until the obstacle
/// leaves, then drives.
#[test]
fn a_robot_boxed_in_by_an_obstacle_waits_for_it_to_leave() {
    let mut w = world(
        "randomize = false\n[[disturbance]]\nkind = \"block-target\"\ndelay = 6.0\nduration = 5.0\nsize = 0.6\n",
    );
    let table = w.bind_names(&["fetch_table2"]).expect("bind");
    let (status, reason) = run_skill(&mut w, "MoveTo", &table, 60.0);
    assert_eq!(status, Status::Success, "{reason:?}");
    let arrived = w.time();
    assert!(arrived < 6.0, "arrived before the obstacle appears: {arrived}");
    while w.time() < 6.5 {
        w.advance();
    }
    let delivery = w.bind_names(&["delivery"]).expect("bind");
    let (status, reason) = run_skill(&mut w, "MoveTo", &delivery, 60.0);
    assert_eq!(status, Status::Success, "{reason:?}");
    let texts: Vec<&str> = w.recorder().events.iter().map(|e| e.text.as_str()).collect();
    assert!(texts.iter().any(|t| t.contains("something blocks the way; waiting")), "{texts:?}");
    assert!(w.time() > 11.0, "it drove once the obstacle left (at 11 s), arriving at {}", w.time());
}
