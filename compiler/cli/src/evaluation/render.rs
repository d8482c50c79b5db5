//! The evaluation as text: the target × scenario table (what `batch` and `report` print),
//! JSON and CSV. Every number is printed with a fixed precision, so equal records give equal
//! bytes.

use super::{Cell, Evaluation};
use policyc_runtime::failure_lines;

/// `success 9, tick-limit 1`: the outcomes of a cell that occurred, in vocabulary order.
fn outcome_summary(cell: &Cell) -> String {
    cell.outcomes.iter().map(|(outcome, count)| format!("{outcome} {count}")).collect::<Vec<_>>().join(", ")
}

/// The table, then the outcomes of cells that were not all successes, the failure reasons and
/// the paired comparisons.
pub fn table(evaluation: &Evaluation) -> String {
    let mut out = format!(
        "{:<8} {:<22} {:>9} {:>5} {:>16} {:>9} {:>9} {:>9} {:>10} {:>9} {:>8}\n",
        "target",
        "scenario",
        "success",
        "rate",
        "95% interval",
        "mean t",
        "median t",
        "p95 t",
        "recoveries",
        "distance",
        "battery"
    );
    for cell in &evaluation.cells {
        out += &format!(
            "{:<8} {:<22} {:>9} {:>4.0}% {:>16} {:>8.1}s {:>8.1}s {:>8.1}s {:>10.2} {:>8.1}m {:>7.0}%\n",
            cell.target,
            cell.scenario,
            format!("{}/{}", cell.successes, cell.episodes),
            100.0 * cell.rate,
            format!("[{:.3}, {:.3}]", cell.interval.0, cell.interval.1),
            cell.time.mean,
            cell.time.median,
            cell.time.p95,
            cell.recoveries,
            cell.distance,
            100.0 * cell.lowest_battery
        );
    }
    out += "(rate: episodes whose goal holds at the end; 95% Wilson interval; times are simulated; \
            recoveries and distance per episode; battery: the lowest any episode reached)\n";
    let unsuccessful: Vec<&Cell> = evaluation.cells.iter().filter(|c| c.successes < c.episodes).collect();
    if !unsuccessful.is_empty() {
        out += "\noutcomes:\n";
        for cell in unsuccessful {
            out += &format!("  {} × {}: {}\n", cell.target, cell.scenario, outcome_summary(cell));
        }
    }
    let failing: Vec<&Cell> = evaluation.cells.iter().filter(|c| !c.failures.is_empty()).collect();
    if !failing.is_empty() {
        out += "\nfailure reasons:\n";
        for cell in failing {
            out += &format!("  {} × {}:\n", cell.target, cell.scenario);
            for line in failure_lines(&cell.failures) {
                out += &format!("    {line}\n");
            }
        }
    }
    if !evaluation.paired.is_empty() {
        out += "\npaired on the same seeds (solved by one target and not the other):\n";
        for pair in &evaluation.paired {
            out += &format!(
                "  {:<22} {} only {}, {} only {}, both {}, of {} seeds\n",
                pair.scenario,
                pair.first,
                pair.first_only,
                pair.second,
                pair.second_only,
                pair.both,
                pair.pairs
            );
        }
    }
    out
}

/// The evaluation as one JSON document (with a trailing newline).
pub fn json(evaluation: &Evaluation) -> Result<String, serde_json::Error> {
    serde_json::to_string_pretty(evaluation).map(|text| text + "\n")
}

/// Quote a CSV field when it needs it (RFC 4180).
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// One row per cell; outcomes and failure reasons as `name=count;…` fields.
pub fn csv(evaluation: &Evaluation) -> String {
    let mut out = String::from(
        "target,scenario,episodes,successes,rate,interval_low,interval_high,mean_time,median_time,p95_time,\
         recoveries,distance,lowest_battery,outcomes,failures\n",
    );
    for cell in &evaluation.cells {
        let outcomes: Vec<String> =
            cell.outcomes.iter().map(|(outcome, count)| format!("{outcome}={count}")).collect();
        let failures: Vec<String> =
            cell.failures.iter().map(|f| format!("{}: {}={}", f.skill, f.reason, f.count)).collect();
        out += &format!(
            "{},{},{},{},{:.4},{:.4},{:.4},{:.3},{:.3},{:.3},{:.3},{:.3},{:.4},{},{}\n",
            csv_field(&cell.target),
            csv_field(&cell.scenario),
            cell.episodes,
            cell.successes,
            cell.rate,
            cell.interval.0,
            cell.interval.1,
            cell.time.mean,
            cell.time.median,
            cell.time.p95,
            cell.recoveries,
            cell.distance,
            cell.lowest_battery,
            csv_field(&outcomes.join(";")),
            csv_field(&failures.join(";"))
        );
    }
    out
}
