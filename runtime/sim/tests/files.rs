//! World and scenario files: the embedded lab loads, and every kind of mistake in a world
//! or scenario file gives its message with the right line. Also: binding policy entities by
//! name, with the list of offered names for an unknown one.

use policyc_sim::{Lab, Scenario, SimWorld, WorldSpec, DEFAULT_WORLD_TOML, NAMED_SCENARIOS};

/// A small valid world: one table with a cube, a delivery station, robot in the middle.
const SMALL: &str = r#"
name = "small"

[room]
size = [6.0, 5.0]

[robot]
start = [0.0, 0.0, 0.0]

[[tables]]
name = "table"
center = [0.0, 2.0]
size = [1.0, 0.6]
height = 0.75
approach = "-y"

[[stations]]
name = "delivery"
role = "delivery"
center = [0.0, -2.0]
size = [0.8, 0.5]
height = 0.6
approach = "+y"

[[cubes]]
name = "box"
position = [0.0, 2.0]
marker = 7
"#;

fn world_error(source: &str) -> String {
    match Lab::from_toml(source, "bad.toml") {
        Ok(_) => panic!("the world should have been refused:\n{source}"),
        Err(e) => e.to_string(),
    }
}

/// The 1-based line of the first occurrence of `needle` in `source`.
fn line_of(source: &str, needle: &str) -> usize {
    let offset = source.find(needle).unwrap_or_else(|| panic!("`{needle}` not in the source"));
    source[..offset].matches('\n').count() + 1
}

#[test]
fn the_embedded_lab_has_the_papers_objects() {
    let lab = Lab::default_lab().expect("the embedded lab loads");
    let names = lab.spec.object_names();
    for expected in [
        "fetch_table1",
        "fetch_table2",
        "fetch_table3",
        "fetch_table4",
        "fetch_table5",
        "delivery",
        "recharge_station",
        "inspection_table",
        "cube",
        "cube1",
        "cube2",
        "cube3",
        "cube4",
        "cube5",
    ] {
        assert!(names.iter().any(|n| n == expected), "missing `{expected}` in {names:?}");
    }
    assert_eq!(lab.spec.maybe_cube("cube"), lab.spec.maybe_cube("cube1"), "`cube` is an alias of cube1");
    assert_eq!(lab.spec.robot_start.position().norm(), 0.0, "the robot starts in the middle");
    assert!(DEFAULT_WORLD_TOML.contains("fetch_table5"));
}

#[test]
fn a_small_valid_world_loads() {
    let lab = Lab::from_toml(SMALL, "small.toml").expect("valid");
    assert_eq!(lab.spec.name, "small");
    assert_eq!(lab.spec.surfaces.len(), 2);
    assert_eq!(lab.spec.cubes[0].marker, 7);
}

#[test]
fn unknown_key_in_a_world_is_reported_on_its_line() {
    let source = SMALL.replace("height = 0.6\n", "height = 0.6\ncolour = \"red\"\n");
    let message = world_error(&source);
    let line = line_of(&source, "colour");
    assert!(message.starts_with(&format!("bad.toml:{line}: unknown field `colour`")), "{message}");
}

#[test]
fn syntax_error_in_a_world_is_reported_on_its_line() {
    let source = SMALL.replace("height = 0.75", "height = = 0.75");
    let message = world_error(&source);
    let line = line_of(&source, "height = = 0.75");
    assert!(message.starts_with(&format!("bad.toml:{line}:")), "{message}");
}

#[test]
fn overlapping_bodies_are_refused() {
    let source = format!(
        "{SMALL}\n[[tables]]\nname = \"crowding\"\ncenter = [0.5, 2.1]\nsize = [1.0, 0.6]\nheight = 0.75\napproach = \"-y\"\n"
    );
    let message = world_error(&source);
    let line = line_of(&source, "name = \"crowding\"");
    assert_eq!(
        message,
        format!(
            "bad.toml:{line}: `crowding` overlaps `table` (line {})",
            line_of(&source, "name = \"table\"")
        )
    );
}

#[test]
fn a_cube_on_no_surface_is_refused() {
    let source = SMALL.replace("position = [0.0, 2.0]", "position = [1.5, 0.0]");
    let message = world_error(&source);
    let line = line_of(&source, "name = \"box\"");
    assert_eq!(message, format!("bad.toml:{line}: cube `box` at (1.5, 0) is on no table or station"));
}

#[test]
fn a_station_the_robot_cannot_reach_is_refused() {
    // A wall across the room cuts the delivery station off from the robot's start.
    let source = format!("{SMALL}\n[[walls]]\nname = \"barrier\"\ncenter = [0.0, -0.6]\nsize = [6.0, 0.1]\n");
    let message = world_error(&source);
    let line = line_of(&source, "name = \"delivery\"");
    assert!(
        message.starts_with(&format!("bad.toml:{line}: the robot cannot reach `delivery` from its start")),
        "{message}"
    );
}

#[test]
fn a_body_outside_the_room_is_refused() {
    let source = SMALL.replace("center = [0.0, 2.0]", "center = [0.0, 2.6]");
    let message = world_error(&source);
    assert!(message.contains("`table` reaches outside the room"), "{message}");
}

#[test]
fn duplicate_names_are_refused() {
    let source = SMALL.replace("name = \"box\"", "name = \"table\"");
    let message = world_error(&source);
    let line = line_of(&source, "name = \"table\"\nposition");
    assert_eq!(
        message,
        format!(
            "bad.toml:{line}: duplicate name `table` (first used on line {})",
            line_of(&source, "name = \"table\"")
        )
    );
}

#[test]
fn a_robot_starting_inside_a_table_is_refused() {
    let source = SMALL.replace("start = [0.0, 0.0, 0.0]", "start = [0.0, 1.8, 0.0]");
    let message = world_error(&source);
    let line = line_of(&source, "start =");
    assert!(
        message.starts_with(&format!("bad.toml:{line}: the robot's start (0, 1.8) is too close")),
        "{message}"
    );
}

#[test]
fn a_station_without_a_role_is_refused() {
    let source = SMALL.replace("role = \"delivery\"\n", "");
    let message = world_error(&source);
    assert!(message.contains("station `delivery` needs a role"), "{message}");
}

#[test]
fn unknown_approach_side_is_refused_with_its_line() {
    let source = SMALL.replace("approach = \"-y\"", "approach = \"north\"");
    let message = world_error(&source);
    let line = line_of(&source, "\"north\"");
    assert!(message.starts_with(&format!("bad.toml:{line}: unknown variant `north`")), "{message}");
}

#[test]
fn bad_battery_parameters_are_refused() {
    let source = format!("{SMALL}\n[battery]\nlow = 1.5\n");
    let message = world_error(&source);
    assert!(message.contains("battery `low` = 1.5 must be between 0 and 1"), "{message}");
}

#[test]
fn world_spec_errors_come_before_the_grid_is_built() {
    let err =
        WorldSpec::from_toml("[room]\nsize = [0.0, 3.0]\n", "tiny.toml").expect_err("a room of no size");
    assert_eq!(err.to_string(), "tiny.toml: the room size must be two positive numbers");
}

// ----- binding --------------------------------------------------------------------------

#[test]
fn unknown_entity_names_are_listed_with_what_the_world_offers() {
    let mut world = SimWorld::default_lab().expect("lab");
    let err = world.bind_names(&["cube", "kitchen", "fridge"]).expect_err("two unknown names");
    let message = err.to_string();
    assert_eq!(err.unknown, vec!["kitchen".to_string(), "fridge".to_string()]);
    assert!(
        message.starts_with("the world `lab` has no object named `kitchen`, `fridge`; it offers: "),
        "{message}"
    );
    assert!(
        message.contains("cube1") && message.contains("delivery") && message.contains("inspection_table"),
        "{message}"
    );
    let ids = world.bind_names(&["cube", "delivery"]).expect("known names");
    assert_eq!(ids.len(), 2);
}

// ----- scenarios ------------------------------------------------------------------------

fn scenario_error(source: &str) -> String {
    match Scenario::from_toml(source, "bad-scenario.toml") {
        Ok(_) => panic!("the scenario should have been refused:\n{source}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn every_named_scenario_exists_and_unknown_names_do_not() {
    for name in NAMED_SCENARIOS {
        let scenario = Scenario::named(name).unwrap_or_else(|| panic!("scenario `{name}`"));
        assert_eq!(scenario.name, *name);
        assert_eq!(scenario.disturbances.is_empty(), *name == "nominal", "{name}");
        let lab = Lab::default_lab().expect("lab");
        SimWorld::new(lab, &scenario, 1).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    assert!(Scenario::named("sunny-day").is_none());
}

#[test]
fn a_scenario_file_parses() {
    let source = r#"
name = "two-faults"
description = "a slip, then an obstacle"

[[disturbance]]
kind = "grasp-slip"
nth = 2

[[disturbance]]
kind = "block-target"
nth_move = 3
duration = 4.0
"#;
    let scenario = Scenario::from_toml(source, "two.toml").expect("valid");
    assert_eq!(scenario.name, "two-faults");
    assert_eq!(scenario.disturbances.len(), 2);
    assert_eq!(scenario.disturbances[0].line, Some(line_of(source, "[[disturbance]]")));
    assert_eq!(
        scenario.disturbances[1].disturbance,
        policyc_sim::Disturbance::BlockTarget { nth_move: 3, delay: 1.0, duration: 4.0, size: 0.5 }
    );
}

#[test]
fn the_documented_scenario_file_parses_and_fits_the_lab() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/every-disturbance.toml");
    let source = std::fs::read_to_string(path).expect("the file is there");
    let scenario = Scenario::from_toml(&source, "every-disturbance.toml").expect("valid");
    assert_eq!(scenario.disturbances.len(), 7);
    let kinds: Vec<String> = scenario
        .disturbances
        .iter()
        .map(|d| format!("{:?}", d.disturbance).split([' ', '{']).next().unwrap_or("").to_string())
        .collect();
    assert_eq!(
        kinds,
        ["BlockTarget", "GraspSlip", "DropCube", "BatteryLevel", "MoveCube", "Emergency", "Person"]
    );
    SimWorld::new(Lab::default_lab().expect("lab"), &scenario, 0).expect("its names are the lab's");
}

#[test]
fn unknown_disturbance_kind_is_reported_on_its_line() {
    let source = "name = \"x\"\n\n[[disturbance]]\nkind = \"earthquake\"\nat = 3.0\n";
    let message = scenario_error(source);
    assert!(message.starts_with("bad-scenario.toml:"), "{message}");
    assert!(message.contains("unknown variant `earthquake`"), "{message}");
    assert!(message.contains("battery-level") && message.contains("emergency"), "lists the kinds: {message}");
    let line: usize = message.split(':').nth(1).and_then(|l| l.parse().ok()).expect("a line number");
    assert!((3..=4).contains(&line), "line of the disturbance table, got {line}: {message}");
}

#[test]
fn unknown_key_in_a_disturbance_is_reported() {
    let source = "[[disturbance]]\nkind = \"emergency\"\nat = 3.0\nlasting = 2.0\n";
    let message = scenario_error(source);
    assert!(message.contains("unknown field `lasting`"), "{message}");
    let line: usize = message.split(':').nth(1).and_then(|l| l.parse().ok()).expect("a line number");
    assert!((1..=4).contains(&line), "{message}");
}

#[test]
fn unknown_top_level_key_in_a_scenario_is_reported_on_its_line() {
    let source = "name = \"x\"\nseed = 3\n";
    assert_eq!(
        scenario_error(source).lines().next().map(str::to_string),
        Some(
            "bad-scenario.toml:2: unknown field `seed`, expected one of `name`, `description`, `randomize`, `extends`, `disturbance`"
                .to_string()
        )
    );
}

#[test]
fn contradictory_triggers_are_refused_with_the_disturbance_line() {
    let source = "name = \"x\"\n\n[[disturbance]]\nkind = \"grasp-slip\"\nnth = 1\nprobability = 0.5\n";
    let message = scenario_error(source);
    assert_eq!(message, "bad-scenario.toml:3: give either `nth` or `probability`, not both");
    let source = "[[disturbance]]\nkind = \"battery-level\"\nlevel = 0.1\n";
    assert_eq!(
        scenario_error(source),
        "bad-scenario.toml:1: battery-level needs exactly one of `at` or `after_carrying`"
    );
    let source = "[[disturbance]]\nkind = \"drop-cube\"\nprobability = 1.5\n";
    assert_eq!(scenario_error(source), "bad-scenario.toml:1: `probability` = 1.5 must be between 0 and 1");
}

#[test]
fn a_scenario_naming_a_cube_the_world_lacks_is_refused_when_the_run_starts() {
    let source =
        "\n[[disturbance]]\nkind = \"move-cube\"\ncube = \"ball\"\nto = \"fetch_table2\"\nat = 4.0\n";
    let scenario = Scenario::from_toml(source, "move.toml").expect("well-formed");
    let lab = Lab::default_lab().expect("lab");
    let err = SimWorld::new(lab, &scenario, 0).expect_err("no cube `ball` in the lab");
    let message = err.to_string();
    assert!(message.starts_with("move.toml:2: the world `lab` has no cube `ball`; it offers: "), "{message}");
}

#[test]
fn worlds_and_scenarios_load_by_name_or_path() {
    assert_eq!(policyc_sim::load_lab("lab").expect("embedded").spec.name, "lab");
    let dir = std::env::temp_dir().join(format!("policyc-sim-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let world_path = dir.join("small.toml");
    std::fs::write(&world_path, SMALL).expect("written");
    let path = world_path.to_string_lossy().to_string();
    assert_eq!(policyc_sim::load_lab(&path).expect("a file").spec.name, "small");
    let missing = policyc_sim::load_lab("no/such/world.toml").expect_err("missing");
    assert!(missing.to_string().starts_with("no/such/world.toml: cannot read the world file"), "{missing}");

    assert_eq!(policyc_sim::load_scenario("emergency").expect("named").name, "emergency");
    let unknown = policyc_sim::load_scenario("sunny").expect_err("unknown");
    assert_eq!(
        unknown.to_string(),
        format!(
            "--scenario: unknown scenario `sunny`; the named scenarios are {}, or give a .toml file",
            NAMED_SCENARIOS.join(", ")
        )
    );
    let scenario_path = dir.join("slip.toml");
    std::fs::write(&scenario_path, "[[disturbance]]\nkind = \"grasp-slip\"\n").expect("written");
    let loaded = policyc_sim::load_scenario(&scenario_path.to_string_lossy()).expect("a file");
    assert_eq!(loaded.disturbances.len(), 1);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(policyc_sim::ticks_for(12.05), 121);
}
