//! choreo facade.
