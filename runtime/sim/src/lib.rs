//! The simulated mobile manipulator (rapier3d + nalgebra): the paper's lab as the default
//! world, implementing the runtime's skill and condition interfaces.
