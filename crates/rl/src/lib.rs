//! Controllers for flying creatures (thesis §5.2–5.3): a small hand-written MLP with Adam, replay
//! memory, CACLA and DDPG updates and their evolutionary variants (Alg. 6–7), trajectory
//! optimisation from keyframes under uncertainty, and checkpoints. Tracked by issue 10.

pub mod checkpoint;
pub mod conv;
pub mod curve;
pub mod dql;
pub mod env;
pub mod episode;
pub mod mlp;
pub mod obstacles;
pub mod plot;
pub mod replay;
pub mod reward;
pub mod trajopt;
pub mod vision;
pub mod visuomotor;
pub mod visuomotor_control;
