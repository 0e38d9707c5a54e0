//! Controllers for flying creatures (thesis §5.2–5.3): a small hand-written MLP with Adam, replay
//! memory, CACLA and DDPG updates and their evolutionary variants (Alg. 6–7), trajectory
//! optimisation from keyframes under uncertainty, and checkpoints (tracked by issue 10); and the
//! parameterized motor skills of §5.2 ([`skill`]: control adaptation over a grid of targets by
//! recollective CMA, differential k-NN regression).

pub mod checkpoint;
pub mod conv;
pub mod correction;
pub mod curriculum;
pub mod curve;
pub mod dql;
pub mod env;
pub mod episode;
pub mod hindsight;
pub mod mirror;
pub mod mlp;
pub mod obstacles;
pub mod plot;
pub mod replay;
pub mod reward;
pub mod selection;
pub mod skill;
pub mod trajopt;
pub mod vision;
pub mod visuomotor;
pub mod visuomotor_control;
