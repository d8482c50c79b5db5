//! `policyc scenarios` (also `policyc run … --scenario help`): the named scenarios of the
//! simulated lab, one line each, so a user never has to find one in an error message.

use crate::io::{write_output, CliError};
use std::process::ExitCode;

/// What each named scenario does, in [`policyc_sim::NAMED_SCENARIOS`] order (a unit test keeps
/// the two lists equal).
pub const SCENARIO_DESCRIPTIONS: &[(&str, &str)] = &[
    ("nominal", "nothing goes wrong"),
    (
        "battery-drain",
        "the battery drops to 15 % after carrying 0.5 m (seed: level 9-18 %, after 0.25-1.5 m)",
    ),
    (
        "cube-moved-after-done",
        "3 s after `cube` rests on `delivery` a person puts it on `fetch_table2` (seed: wait 1.5-6 s, spot)",
    ),
    (
        "nav-blocked",
        "1 s into the first MoveTo an obstacle stands on its goal for 14 s (seed: delay, 7-24.5 s, size)",
    ),
    ("grasp-failure", "the first grasp slips (seed: how long the slip takes to show, 0.2-1.5 s)"),
    ("cube-dropped", "the first carried cube slips from the gripper after 1 m (seed: after 0.5-2.5 m)"),
    ("emergency", "the emergency stop is pressed at 6 s for 8 s (seed: at 3-9 s, for 4-12 s)"),
    ("random-faults", "every grasp slips with p = 0.2, every carry drops with p = 0.15 (seed: which, where)"),
    (
        "person-crossing",
        "a person walks across the room and back at 0.8 m/s from 2 s on (seed: path, start 0-6 s, speed)",
    ),
];

/// The list as printed: `name  description` lines, then where scenario files are described.
pub fn listing() -> String {
    let width = SCENARIO_DESCRIPTIONS.iter().map(|(name, _)| name.len()).max().unwrap_or(0);
    let mut out = String::new();
    for (name, description) in SCENARIO_DESCRIPTIONS {
        out += &format!("{name:<width$}  {description}\n");
    }
    out += "every seed also varies the cube poses, the robot's start, perception misses and noise;\n";
    out += "or the path of a scenario TOML file (see the README, \"Scenario files\")\n";
    out
}

/// `run --help`'s text for `--scenario`: one line per named scenario.
pub fn help_text() -> String {
    let mut out =
        String::from("A scenario by name, a scenario TOML file, or `help` to list the named ones:\n");
    for (name, description) in SCENARIO_DESCRIPTIONS {
        out += &format!("{name}: {description}\n");
    }
    out += "Every seed also varies the cube poses, the robot's start, perception misses and noise.";
    out
}

pub fn run() -> Result<ExitCode, CliError> {
    write_output(None, &listing())?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_named_scenario_is_described_in_order() {
        let described: Vec<&str> = SCENARIO_DESCRIPTIONS.iter().map(|(name, _)| *name).collect();
        assert_eq!(described, policyc_sim::NAMED_SCENARIOS);
        for (name, _) in SCENARIO_DESCRIPTIONS {
            assert!(policyc_sim::Scenario::named(name).is_some(), "{name} is a built-in scenario");
            assert!(help_text().contains(&format!("\n{name}: ")), "`run --help` lists {name}");
        }
    }
}
