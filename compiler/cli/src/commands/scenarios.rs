//! `policyc scenarios` (also `policyc run … --scenario help`): the named scenarios of the
//! simulated lab, one line each, so a user never has to find one in an error message.

use crate::io::{write_output, CliError};
use std::process::ExitCode;

/// What each named scenario does, in [`policyc_sim::NAMED_SCENARIOS`] order (a unit test keeps
/// the two lists equal).
pub const SCENARIO_DESCRIPTIONS: &[(&str, &str)] = &[
    ("nominal", "no disturbance"),
    ("battery-drain", "the battery drops to 15% once the robot has carried a cube 0.5 m"),
    ("cube-moved-after-done", "3 s after the cube rests on `delivery` a person puts it on `fetch_table2`"),
    ("nav-blocked", "an obstacle blocks the target of the first MoveTo 1 s after it starts, for 8 s"),
    ("grasp-failure", "the first grasp slips (Pick fails once)"),
    ("cube-dropped", "the cube slips from the gripper after being carried 1 m, once"),
    ("emergency", "the emergency stop is pressed at 6 s and released at 14 s"),
    ("random-faults", "seeded: each grasp slips with p = 0.2; a carried cube drops after 1 m with p = 0.15"),
];

/// The list as printed: `name  description` lines, then where scenario files are described.
pub fn listing() -> String {
    let width = SCENARIO_DESCRIPTIONS.iter().map(|(name, _)| name.len()).max().unwrap_or(0);
    let mut out = String::new();
    for (name, description) in SCENARIO_DESCRIPTIONS {
        out += &format!("{name:<width$}  {description}\n");
    }
    out += "or the path of a scenario TOML file (see the README, \"Scenario files\")\n";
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
        }
    }
}
