//! The one skill and condition interface shared by every target and every world.
//!
//! A BT action node and an FSM state wrap the same [`Skill`] object (the paper's
//! Algorithms "MoveTo behavior" / "MoveTo state"): only the container differs.

use policyc_ir::model::EntityId;

/// What a running skill reports when polled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    Running,
    Success,
    Failure,
}

/// An asynchronous skill: started with ground arguments, polled once per tick, cancellable.
pub trait Skill<W: ?Sized> {
    /// Begin executing with ground arguments (entity ids of the policy's model).
    fn start(&mut self, world: &mut W, args: &[EntityId]);
    /// Advance by one tick and report progress. Called only between `start` and the end.
    fn poll(&mut self, world: &mut W) -> Status;
    /// Stop at once, leaving the world consistent (a preempted MoveTo stops the base).
    fn cancel(&mut self, world: &mut W);
    /// Why the last `poll` returned `Failure` ("path blocked", "grasp slipped").
    fn failure_reason(&self) -> Option<&str> {
        None
    }
}

/// A condition implementation: does `name(args)` hold in the world now?
pub type ConditionFn<W> = Box<dyn Fn(&W, &[EntityId]) -> bool>;

/// A world the policy runs against: the symbolic fact set, or the physics simulator.
pub trait World {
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
