//! The one skill and condition interface shared by every target and every world.
//!
//! A BT action node and an FSM state wrap the same [`Skill`] object (the paper's
//! Algorithms "MoveTo behavior" / "MoveTo state"): only the container differs.
//!
//! A world also says what it implements ([`World::implemented`]: each skill's and condition's
//! parameters with their *kinds*), so binding a policy checks names, arities and argument
//! kinds before the first tick instead of failing at every call.

use std::fmt;

use policyc_ir::model::EntityId;

/// What a running skill reports when polled (and what a BT node or HFSM container returns).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    /// Not finished: poll again next tick.
    Running,
    /// Finished and achieved what it was for.
    Success,
    /// Finished without achieving it ([`Skill::failure_reason`] says why).
    Failure,
}

/// What a skill reports while it stops after [`Skill::cancel`] ([`Skill::poll_cancel`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CancelStatus {
    /// Still stopping (the base is braking, the ROS action has not confirmed its cancel yet):
    /// the engine asks again on the next tick, and starts no other skill meanwhile.
    Cancelling,
    /// Stopped: the world is consistent and another skill may start.
    Cancelled,
}

/// An asynchronous skill: started with ground arguments, polled once per tick, cancellable.
///
/// Every method is called on the thread that runs the policy ([`crate::run`] or
/// [`crate::Session::step`]), inside a tick, and should return quickly: a skill that talks to a
/// robot sends its goal in `start` and looks at the driver's state in `poll`; it never blocks
/// waiting for the robot (a blocking call stretches the tick; with a tick rate it is reported as
/// an overrun, see [`crate::TickRate`]).
///
/// Cancelling is a request: [`Skill::cancel`] asks the skill to stop and [`Skill::poll_cancel`]
/// says whether it has. The engine calls `poll_cancel` right after `cancel`, in the same tick,
/// and then once at the start of every later tick until it answers
/// [`CancelStatus::Cancelled`]; until then no other skill starts (one skill at a time holds
/// through slow cancels). A skill that stops inside `cancel` keeps the default `poll_cancel`.
pub trait Skill<W: ?Sized> {
    /// Begin executing with ground arguments (entity ids of the policy's model; a world that
    /// wants names, types or its own data for them looks them up in an
    /// [`crate::Entities`] table it built from the same model).
    fn start(&mut self, world: &mut W, args: &[EntityId]);
    /// Advance by one tick and report progress. Called only between `start` and the end.
    fn poll(&mut self, world: &mut W) -> Status;
    /// Stop, leaving the world consistent (a preempted MoveTo stops the base). A skill that
    /// cannot stop at once starts stopping here and reports progress from
    /// [`Skill::poll_cancel`]. Not called again until the skill has been started again.
    fn cancel(&mut self, world: &mut W);
    /// After [`Skill::cancel`]: has the skill stopped? Called in the tick of the cancel and then
    /// once per tick (before the executor runs) until it returns [`CancelStatus::Cancelled`].
    /// Default: `Cancelled`, for a skill that stops inside `cancel`.
    fn poll_cancel(&mut self, world: &mut W) -> CancelStatus {
        let _ = world;
        CancelStatus::Cancelled
    }
    /// Why the last `poll` returned `Failure` ("path blocked", "grasp slipped").
    fn failure_reason(&self) -> Option<&str> {
        None
    }
}

/// A condition implementation: does `name(args)` hold in the world now? Read whenever an
/// executor evaluates the condition (possibly several times a tick), on the thread that runs
/// the policy; it only reads the world.
pub type ConditionFn<W> = Box<dyn Fn(&W, &[EntityId]) -> bool>;

/// One parameter of a world's skill or condition: its name (for messages) and its kind, in the
/// world's own words (`Object`, `Location`). A policy parameter fits a kind when its declared
/// type, or one of that type's supertypes, has the kind's name.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct ParamSignature {
    pub name: String,
    pub kind: String,
}

/// A skill or condition as a world implements it: `Pick(o: Object)`, `Search`.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Signature {
    pub name: String,
    pub params: Vec<ParamSignature>,
}

impl Signature {
    /// `Signature::new("Place", &[("o", "Object"), ("at", "Location")])`.
    pub fn new(name: &str, params: &[(&str, &str)]) -> Signature {
        Signature {
            name: name.to_string(),
            params: params
                .iter()
                .map(|(name, kind)| ParamSignature { name: name.to_string(), kind: kind.to_string() })
                .collect(),
        }
    }

    /// `(o: Object, at: Location)`; `()` for none.
    pub fn params_text(&self) -> String {
        let params: Vec<String> = self.params.iter().map(|p| format!("{}: {}", p.name, p.kind)).collect();
        format!("({})", params.join(", "))
    }
}

impl fmt::Display for Signature {
    /// `Place(o: Object, at: Location)`; a parameterless one is just its name, as in a `.pol` file.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.params.is_empty() {
            f.write_str(&self.name)
        } else {
            write!(f, "{}{}", self.name, self.params_text())
        }
    }
}

/// Everything a world implements. One name may come with several arities (the lab's
/// `Search(o)` and the paper's parameterless `Search`); the skill or condition object then
/// looks at the number of arguments it is given.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Implemented {
    pub skills: Vec<Signature>,
    pub conditions: Vec<Signature>,
}

/// A world the policy runs against: the symbolic fact set, or the physics simulator.
pub trait World {
    /// How messages name this world: "the lab", "the symbolic world".
    fn description(&self) -> String;
    /// The signatures of every skill and condition this world implements. Binding checks the
    /// policy's declarations against them (name, arity, kinds) before the first tick; only a
    /// skill or condition listed here is asked for with [`World::maybe_skill`] /
    /// [`World::maybe_condition`].
    fn implemented(&self) -> Implemented;
    /// Whether policy entity `entity` can be an argument of kind `kind` (a table cannot be
    /// the lab's `Object`, which is a cube). `Err` says what the entity is instead. Called
    /// after the world has bound the policy's entities. Default: every entity fits.
    fn check_argument(&self, kind: &str, entity: EntityId) -> Result<(), String> {
        let _ = (kind, entity);
        Ok(())
    }
    /// A fresh instance of the skill called `name`, or `None` if this world does not implement it.
    fn maybe_skill(&self, name: &str) -> Option<Box<dyn Skill<Self>>>;
    /// The implementation of condition `name`, or `None` if this world does not implement it.
    fn maybe_condition(&self, name: &str) -> Option<ConditionFn<Self>>;
    /// Advance world time by one tick (physics steps, scripted disturbances, battery drain).
    fn advance(&mut self);
    /// Current world time in seconds (symbolic worlds: ticks).
    fn time(&self) -> f64;
    /// Whether scripted disturbances are still to come. A BT (or HFSM) whose goal holds keeps
    /// ticking while this is true, so the run shows how it reacts to them (the cube moved back
    /// after the task is done); when it is false the run ends with success. Default: none.
    fn disturbances_pending(&self) -> bool {
        false
    }
    /// Whether an emergency stop holds the robot still now: a run that ends without success
    /// while it does reports [`crate::Outcome::StoppedByEmergency`]. Default: never.
    fn emergency_stop_pressed(&self) -> bool {
        false
    }
}
