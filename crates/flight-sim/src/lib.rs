//! Physically simulated flying creatures (thesis ch. 5): articulated rigid bodies with a
//! free-floating base (Featherstone dynamics), semi-implicit integration, PD servos, thin-shell
//! wing polygons with per-polygon lift and drag (Eq. 5.12), gravity, ground and water; creature,
//! keyframe and obstacle-world files; and a synthetic depth camera for visuomotor control.
//! Tracked by issue 9.
