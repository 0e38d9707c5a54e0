//! Shadow rendering and cost kernels for shadow theatre (thesis ch. 3).

pub mod stage;
pub mod target;
