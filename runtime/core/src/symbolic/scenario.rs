//! Scenario files for the symbolic world: the initial facts, skill durations, scripted
//! disturbances and seeded random failures of one run.
//!
//! ```toml
//! name = "battery drops in transport"
//! initial = ["RobotAt(home)"]        # true at tick 0, besides every `always` goal
//! random_failures = 0.0              # probability that a skill call fails (seeded)
//! durations = { MoveTo = 6 }         # ticks per call, overriding the defaults
//!
//! [[event]]
//! tick = 14
//! drop_battery = true                # same as clear = "BatteryOk"
//!
//! [[event]]
//! tick = 0
//! fail = "MoveTo(cube)"              # or "MoveTo": any ground instance
//! count = 1                          # the next `count` calls fail (default 1)
//! reason = "path blocked"
//!
//! [[event]]
//! tick = 60
//! clear = "ObjectAt(cube, _)"        # `_` matches any entity (clear only)
//! set = "ObjectAt(cube, table)"      # one event may set and clear: clear applies first
//! ```
//!
//! Unknown keys are errors, and every error carries the line and column it refers to.

use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;

use policyc_ir::model::{ConditionId, EntityId, GroundAtom, Model, SkillId};
use serde::Deserialize;
use toml::Spanned;

/// A scenario file that cannot be used, with the position it refers to (1-based).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScenarioError {
    pub line: usize,
    pub column: usize,
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.line, self.column, self.message)
    }
}

impl std::error::Error for ScenarioError {}

/// An atom to clear: `None` arguments are `_` and match any entity.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AtomQuery {
    pub condition: ConditionId,
    pub args: Vec<Option<EntityId>>,
}

impl AtomQuery {
    pub fn exact(atom: &GroundAtom) -> AtomQuery {
        AtomQuery { condition: atom.condition, args: atom.args.iter().copied().map(Some).collect() }
    }

    pub fn matches(&self, args: &[EntityId]) -> bool {
        self.args.len() == args.len()
            && self.args.iter().zip(args).all(|(want, got)| want.is_none_or(|w| w == *got))
    }
}

/// What a scripted disturbance does.
#[derive(Clone, Debug, PartialEq)]
pub enum DisturbanceKind {
    /// An outside agent makes a fact true (exclusive conditions drop their other instance).
    Set(GroundAtom),
    /// An outside agent makes matching facts false.
    Clear(AtomQuery),
    /// The next `count` calls of `skill` (with exactly `args`, when given) fail with `reason`.
    FailNext { skill: SkillId, args: Option<Vec<EntityId>>, count: u32, reason: String },
}

/// A disturbance at world tick `tick` (applied when the world reaches that tick, before the
/// policy's tick; tick 0 applies before the first tick).
#[derive(Clone, Debug, PartialEq)]
pub struct Disturbance {
    pub tick: u64,
    pub kind: DisturbanceKind,
}

/// A resolved scenario: names checked against the policy's model.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scenario {
    pub name: Option<String>,
    /// Facts true at tick 0 in addition to the task's `always` goals.
    pub initial: Vec<GroundAtom>,
    /// Probability in `[0, 1]` that a skill call fails, drawn from the seeded PRNG.
    pub random_failures: f64,
    /// Ticks per call of a skill, overriding the defaults.
    pub durations: BTreeMap<SkillId, u32>,
    /// In file order; the world applies them sorted by tick (stable).
    pub events: Vec<Disturbance>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    description: Option<String>,
    #[serde(default)]
    initial: Vec<Spanned<String>>,
    random_failures: Option<Spanned<f64>>,
    #[serde(default)]
    durations: BTreeMap<Spanned<String>, Spanned<i64>>,
    #[serde(default)]
    event: Vec<Spanned<RawEvent>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEvent {
    tick: Option<Spanned<i64>>,
    set: Option<Spanned<String>>,
    clear: Option<Spanned<String>>,
    fail: Option<Spanned<String>>,
    count: Option<Spanned<i64>>,
    reason: Option<String>,
    drop_battery: Option<Spanned<bool>>,
}

/// `ObjectAt(cube, _)` split into its name and arguments.
struct ParsedAtom<'a> {
    name: &'a str,
    args: Vec<&'a str>,
}

impl Scenario {
    /// Parse and resolve a scenario file against the model of the policy it will run with.
    pub fn parse(text: &str, model: &Model) -> Result<Scenario, ScenarioError> {
        let raw: RawScenario = toml::from_str(text).map_err(|error| {
            let offset = error.span().map_or(0, |span| span.start);
            error_at(text, offset, error.message().trim_end().to_string())
        })?;
        let resolver = Resolver { text, model };
        let _ = raw.description;

        let mut scenario = Scenario { name: raw.name, ..Scenario::default() };
        for fact in &raw.initial {
            scenario.initial.push(resolver.ground_atom(fact)?);
        }
        if let Some(probability) = raw.random_failures {
            let value = *probability.get_ref();
            if !(0.0..=1.0).contains(&value) {
                return Err(resolver.error(
                    probability.span(),
                    format!("random_failures must be a probability between 0 and 1, not {value}"),
                ));
            }
            scenario.random_failures = value;
        }
        for (skill, ticks) in &raw.durations {
            let Some(id) = model.maybe_skill(skill.get_ref()) else {
                return Err(resolver.error(skill.span(), resolver.unknown_skill(skill.get_ref())));
            };
            let value = *ticks.get_ref();
            if !(1..=u32::MAX as i64).contains(&value) {
                return Err(
                    resolver.error(ticks.span(), format!("a duration is at least 1 tick, not {value}"))
                );
            }
            scenario.durations.insert(id, value as u32);
        }
        for event in &raw.event {
            resolver.event(event, &mut scenario.events)?;
        }
        Ok(scenario)
    }
}

struct Resolver<'a> {
    text: &'a str,
    model: &'a Model,
}

impl Resolver<'_> {
    fn error(&self, span: Range<usize>, message: String) -> ScenarioError {
        error_at(self.text, span.start, message)
    }

    fn unknown_skill(&self, name: &str) -> String {
        let known: Vec<&str> = self.model.skills.iter().map(|s| s.name.as_str()).collect();
        format!("unknown skill `{name}`; the policy declares: {}", known.join(", "))
    }

    fn event(&self, event: &Spanned<RawEvent>, out: &mut Vec<Disturbance>) -> Result<(), ScenarioError> {
        let raw = event.get_ref();
        let tick = match &raw.tick {
            Some(tick) if *tick.get_ref() < 0 => {
                return Err(
                    self.error(tick.span(), format!("tick must be 0 or more, not {}", tick.get_ref()))
                );
            }
            Some(tick) => *tick.get_ref() as u64,
            None => 0,
        };
        let mut actions = 0;
        if let Some(clear) = &raw.clear {
            actions += 1;
            out.push(Disturbance { tick, kind: DisturbanceKind::Clear(self.atom_query(clear)?) });
        }
        if let Some(drop) = &raw.drop_battery {
            if *drop.get_ref() {
                actions += 1;
                let Some(battery) = self.model.maybe_condition("BatteryOk") else {
                    return Err(
                        self.error(drop.span(), "drop_battery needs a condition `BatteryOk`".to_string())
                    );
                };
                out.push(Disturbance {
                    tick,
                    kind: DisturbanceKind::Clear(AtomQuery { condition: battery, args: Vec::new() }),
                });
            }
        }
        if let Some(set) = &raw.set {
            actions += 1;
            out.push(Disturbance { tick, kind: DisturbanceKind::Set(self.ground_atom(set)?) });
        }
        if let Some(fail) = &raw.fail {
            actions += 1;
            let count = match &raw.count {
                Some(count) if !(1..=u32::MAX as i64).contains(count.get_ref()) => {
                    return Err(self
                        .error(count.span(), format!("count must be at least 1, not {}", count.get_ref())));
                }
                Some(count) => *count.get_ref() as u32,
                None => 1,
            };
            let (skill, args) = self.skill_call(fail)?;
            let reason = raw.reason.clone().unwrap_or_else(|| "scripted failure".to_string());
            out.push(Disturbance { tick, kind: DisturbanceKind::FailNext { skill, args, count, reason } });
        } else if let Some(count) = &raw.count {
            return Err(self.error(count.span(), "`count` belongs to a `fail` event".to_string()));
        }
        if actions == 0 {
            return Err(self.error(
                event.span(),
                "an event needs one of `set`, `clear`, `fail` or `drop_battery = true`".to_string(),
            ));
        }
        Ok(())
    }

    fn parse_atom<'t>(&self, text: &'t Spanned<String>) -> Result<ParsedAtom<'t>, ScenarioError> {
        let source = text.get_ref().as_str();
        let bad = |message: String| self.error(text.span(), message);
        let (name, rest) = match source.find('(') {
            Some(open) => (&source[..open], Some(&source[open + 1..])),
            None => (source, None),
        };
        let name = name.trim();
        if name.is_empty() || !name.chars().all(|c| c.is_alphanumeric() || c == '_') {
            return Err(bad(format!("`{source}` is not an atom like `ObjectAt(cube, delivery)`")));
        }
        let mut args = Vec::new();
        if let Some(rest) = rest {
            let Some(inner) = rest.trim_end().strip_suffix(')') else {
                return Err(bad(format!("`{source}`: missing `)`")));
            };
            for part in inner.split(',') {
                let arg = part.trim();
                if arg.is_empty() || !arg.chars().all(|c| c.is_alphanumeric() || c == '_') {
                    return Err(bad(format!("`{source}`: `{arg}` is not an entity name")));
                }
                args.push(arg);
            }
        }
        Ok(ParsedAtom { name, args })
    }

    /// Resolve argument names to entities and check them against parameter types.
    fn arguments(
        &self,
        text: &Spanned<String>,
        parsed: &ParsedAtom<'_>,
        params: &[policyc_ir::model::ParamDef],
        allow_wildcard: bool,
    ) -> Result<Vec<Option<EntityId>>, ScenarioError> {
        if parsed.args.len() != params.len() {
            return Err(self.error(
                text.span(),
                format!(
                    "`{}` takes {} argument{}, `{}` gives {}",
                    parsed.name,
                    params.len(),
                    if params.len() == 1 { "" } else { "s" },
                    text.get_ref(),
                    parsed.args.len()
                ),
            ));
        }
        let mut out = Vec::with_capacity(params.len());
        for (arg, param) in parsed.args.iter().zip(params) {
            if *arg == "_" {
                if !allow_wildcard {
                    return Err(self.error(
                        text.span(),
                        format!("`_` is only allowed in `clear`: `{}`", text.get_ref()),
                    ));
                }
                out.push(None);
                continue;
            }
            let Some(entity) = self.model.maybe_entity(arg) else {
                let known: Vec<&str> = self.model.entities.iter().map(|e| e.name.as_str()).collect();
                return Err(self.error(
                    text.span(),
                    format!("unknown entity `{arg}`; the policy declares: {}", known.join(", ")),
                ));
            };
            let entity_type = self.model.entity(entity).ty;
            if !self.model.is_subtype(entity_type, param.ty) {
                return Err(self.error(
                    text.span(),
                    format!(
                        "`{arg}` is {}, but `{}` expects {}",
                        with_article(&self.model.ty(entity_type).name),
                        param.name,
                        with_article(&self.model.ty(param.ty).name)
                    ),
                ));
            }
            out.push(Some(entity));
        }
        Ok(out)
    }

    fn condition(&self, text: &Spanned<String>, name: &str) -> Result<ConditionId, ScenarioError> {
        self.model.maybe_condition(name).ok_or_else(|| {
            let known: Vec<&str> = self.model.conditions.iter().map(|c| c.name.as_str()).collect();
            self.error(
                text.span(),
                format!("unknown condition `{name}`; the policy declares: {}", known.join(", ")),
            )
        })
    }

    fn ground_atom(&self, text: &Spanned<String>) -> Result<GroundAtom, ScenarioError> {
        let parsed = self.parse_atom(text)?;
        let condition = self.condition(text, parsed.name)?;
        let args = self.arguments(text, &parsed, &self.model.condition(condition).params, false)?;
        Ok(GroundAtom { condition, args: args.into_iter().flatten().collect() })
    }

    fn atom_query(&self, text: &Spanned<String>) -> Result<AtomQuery, ScenarioError> {
        let parsed = self.parse_atom(text)?;
        let condition = self.condition(text, parsed.name)?;
        let args = self.arguments(text, &parsed, &self.model.condition(condition).params, true)?;
        Ok(AtomQuery { condition, args })
    }

    /// `MoveTo` (any call) or `MoveTo(cube)` (calls with these arguments).
    fn skill_call(&self, text: &Spanned<String>) -> Result<(SkillId, Option<Vec<EntityId>>), ScenarioError> {
        let parsed = self.parse_atom(text)?;
        let Some(skill) = self.model.maybe_skill(parsed.name) else {
            return Err(self.error(text.span(), self.unknown_skill(parsed.name)));
        };
        if !text.get_ref().contains('(') {
            return Ok((skill, None));
        }
        let args = self.arguments(text, &parsed, &self.model.skill(skill).params, false)?;
        Ok((skill, Some(args.into_iter().flatten().collect())))
    }
}

/// `a Location`, `an Object`.
fn with_article(name: &str) -> String {
    let vowel = name.chars().next().is_some_and(|c| "AEIOUaeiou".contains(c));
    format!("{} {name}", if vowel { "an" } else { "a" })
}

/// 1-based line and column (in characters) of a byte offset.
fn error_at(text: &str, offset: usize, message: String) -> ScenarioError {
    let offset = offset.min(text.len());
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    ScenarioError { line, column, message }
}
