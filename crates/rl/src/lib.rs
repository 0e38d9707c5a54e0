//! Controllers for flying creatures (thesis §5.2–5.3): a small hand-written MLP with Adam, replay
//! memory, CACLA and DDPG updates and their evolutionary variants (Alg. 6–7), trajectory
//! optimisation from keyframes under uncertainty, parameterized motor skills by grid sampling
//! with differential k-NN regression (Eq. 5.9), and checkpoints. Tracked by issue 10.
