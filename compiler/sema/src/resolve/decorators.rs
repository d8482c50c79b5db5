//! The `retry`, `backoff` and `timeout` clauses of a skill: each value checked as written (the
//! parser accepts any sign, number and unit so that every mistake gets its own diagnostic),
//! each clause at most once, and `backoff` only together with `retry`.
// A check returns its diagnostic by value: it runs once per clause, so the size of the `Err`
// does not matter.
#![allow(clippy::result_large_err)]

use policyc_ir::model::{format_duration_ms, Decorators};
use policyc_syntax::ast::{DecoratorKind, Quantity};
use policyc_syntax::{Code, Diagnostic, Edit, Fix, Span};

/// More extra attempts than anyone means (and a bound on the runtime's counters).
pub(super) const MAX_RETRY: u32 = 1000;

/// One day: longer waits are certainly a typo (`backoff 2000s` meant `2000ms`).
const MAX_DURATION_MS: f64 = 86_400_000.0;

/// The clauses of one skill, collected in source order.
#[derive(Default)]
pub(super) struct DecoratorClauses {
    decorators: Decorators,
    /// Span of each clause seen (even a broken one, so a second one is still a duplicate).
    seen: [Option<Span>; 3],
}

fn slot(kind: DecoratorKind) -> usize {
    match kind {
        DecoratorKind::Retry => 0,
        DecoratorKind::Backoff => 1,
        DecoratorKind::Timeout => 2,
    }
}

impl DecoratorClauses {
    /// Check one clause of skill `skill`; problems go to `diagnostics`.
    pub(super) fn add(
        &mut self,
        skill: &str,
        kind: DecoratorKind,
        value: &Quantity,
        span: Span,
        diagnostics: &mut Vec<Diagnostic>,
    ) {
        let keyword = kind.keyword();
        if let Some(first) = self.seen[slot(kind)] {
            diagnostics.push(
                Diagnostic::new(
                    Code::DuplicateClause,
                    format!("skill `{skill}` declares `{keyword}` twice"),
                    span,
                )
                .with_primary_message(format!("second `{keyword}`"))
                .with_label(first, format!("first `{keyword}` here"))
                .with_help(format!("keep one `{keyword}` clause")),
            );
            return;
        }
        self.seen[slot(kind)] = Some(span);
        let checked = match kind {
            DecoratorKind::Retry => retry_count(value).map(|count| self.decorators.retry = Some(count)),
            DecoratorKind::Backoff => duration_ms(kind, value).map(|ms| self.decorators.backoff_ms = ms),
            DecoratorKind::Timeout => duration_ms(kind, value).and_then(|ms| {
                if ms == 0 {
                    Err(Diagnostic::new(
                        Code::ZeroTimeout,
                        format!(
                            "`timeout {}` would cancel every attempt of `{skill}` as it starts",
                            written(value)
                        ),
                        value.span,
                    )
                    .with_primary_message("zero timeout")
                    .with_help(
                        "give the longest time an attempt may take, e.g. `timeout 30s`, or remove `timeout`",
                    ))
                } else {
                    self.decorators.timeout_ms = Some(ms);
                    Ok(())
                }
            }),
        };
        if let Err(diagnostic) = checked {
            diagnostics.push(diagnostic);
        }
    }

    /// The checked clauses; warns about a `backoff` that has no `retry` to wait for.
    pub(super) fn finish(self, skill: &str, diagnostics: &mut Vec<Diagnostic>) -> Decorators {
        if let (Some(backoff), None) =
            (self.seen[slot(DecoratorKind::Backoff)], self.seen[slot(DecoratorKind::Retry)])
        {
            diagnostics.push(
                Diagnostic::new(
                    Code::BackoffWithoutRetry,
                    format!("`backoff` has no effect: skill `{skill}` has no `retry`"),
                    backoff,
                )
                .with_primary_message("nothing waits for this")
                .with_help("add `retry N` (N more attempts after a failure, each after the backoff), or remove `backoff`"),
            );
        }
        self.decorators
    }
}

/// The value as the author wrote it, for messages.
fn written(value: &Quantity) -> String {
    format!(
        "{}{}{}",
        if value.negative { "-" } else { "" },
        value.number,
        value.unit.as_deref().unwrap_or("")
    )
}

fn retry_count(value: &Quantity) -> Result<u32, Diagnostic> {
    let text = written(value);
    if value.negative {
        return Err(Diagnostic::new(Code::NegativeValue, format!("`retry {text}` is negative"), value.span)
            .with_primary_message("fewer than zero retries")
            .with_help("`retry 0` makes the first failure final; `retry 2` allows two more attempts"));
    }
    if let Some(unit) = &value.unit {
        return Err(Diagnostic::new(
            Code::InvalidRetryCount,
            format!("`retry {text}`: `retry` counts attempts, `{unit}` is not a count"),
            value.span,
        )
        .with_primary_message("a count has no unit")
        .with_help(format!(
            "write `retry {}`; to wait between attempts, add `backoff {text}`",
            value.number
        )));
    }
    match value.number.parse::<u32>() {
        Ok(count) if count <= MAX_RETRY => Ok(count),
        Ok(_) | Err(_) if !value.number.contains('.') => Err(Diagnostic::new(
            Code::InvalidRetryCount,
            format!("`retry {text}` is more than {MAX_RETRY} retries"),
            value.span,
        )
        .with_primary_message("too many")
        .with_help(format!(
            "allow at most `retry {MAX_RETRY}`; a skill without `retry` is restarted without limit"
        ))),
        _ => Err(Diagnostic::new(
            Code::InvalidRetryCount,
            format!("`retry {text}` is not a whole number of attempts"),
            value.span,
        )
        .with_primary_message("a fraction of an attempt")
        .with_help("write a whole number, e.g. `retry 2`")),
    }
}

fn duration_ms(kind: DecoratorKind, value: &Quantity) -> Result<u64, Diagnostic> {
    let keyword = kind.keyword();
    let text = written(value);
    let example =
        if kind == DecoratorKind::Backoff { "`backoff 500ms` or `backoff 2s`" } else { "`timeout 30s`" };
    if value.negative {
        return Err(Diagnostic::new(
            Code::NegativeValue,
            format!("`{keyword} {text}` is negative"),
            value.span,
        )
        .with_primary_message("a duration below zero")
        .with_help(format!("durations are zero or more, e.g. {example}")));
    }
    let number: f64 = value.number.parse().unwrap_or(f64::INFINITY);
    let scale = match value.unit.as_deref() {
        None => {
            // Offer both readings; seconds first (a bare `30` is usually meant as seconds).
            let end = Span { start: value.span.end, ..value.span };
            return Err(Diagnostic::new(
                Code::InvalidDuration,
                format!("`{keyword} {text}` has no unit"),
                value.span,
            )
            .with_primary_message("seconds or milliseconds?")
            .with_help(format!("write `{text}s` or `{text}ms`"))
            .with_fix(Fix {
                message: format!("write `{text}s`"),
                edits: vec![Edit { span: end, replacement: "s".to_string() }],
            }));
        }
        Some("ms") => 1.0,
        Some("s") => 1000.0,
        Some(unit) => {
            let hint = match unit {
                "min" | "m" => format!("; `{text}` is `{}`", format_seconds(number * 60.0)),
                "h" => format!("; `{text}` is `{}`", format_seconds(number * 3600.0)),
                "sec" | "secs" | "second" | "seconds" => format!("; write `{}s`", value.number),
                "msec" | "millis" => format!("; write `{}ms`", value.number),
                _ => String::new(),
            };
            return Err(Diagnostic::new(
                Code::InvalidDuration,
                format!("`{keyword} {text}`: unknown unit `{unit}`"),
                value.span,
            )
            .with_primary_message("not `ms` or `s`")
            .with_help(format!("durations are written in `ms` or `s`, e.g. {example}{hint}")));
        }
    };
    let ms = number * scale;
    if ms > MAX_DURATION_MS {
        return Err(Diagnostic::new(
            Code::InvalidDuration,
            format!("`{keyword} {text}` is longer than a day"),
            value.span,
        )
        .with_primary_message("too long")
        .with_help(format!("durations are at most `86400s`; did you mean `{}ms`?", value.number)));
    }
    if ms.fract() != 0.0 {
        return Err(Diagnostic::new(
            Code::InvalidDuration,
            format!("`{keyword} {text}` is finer than the millisecond the runtime counts"),
            value.span,
        )
        .with_primary_message("below a millisecond")
        .with_help(format!(
            "round to whole milliseconds, e.g. `{}`",
            format_duration_ms(ms.round() as u64)
        )));
    }
    Ok(ms as u64)
}

/// `120s` for 120 seconds (used in unit hints).
fn format_seconds(seconds: f64) -> String {
    format!("{seconds}s")
}
