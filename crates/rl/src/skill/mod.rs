//! Parameterized motor skills by trajectory optimization and regression (thesis §5.2): a base
//! controller repeats a reference trajectory (Eqs. 5.1–5.4) modulated by a few skill
//! parameters X; control adaptation (Eqs. 5.5–5.8) finds X for every target of a grid around
//! the creature, the grid solved in turn by recollective CMA (Algorithm 4); at run time the
//! differential k-NN regression of Eq. 5.9 picks X for any wanted task.

pub mod construct;
pub mod controller;
pub mod cycle;
pub mod reference;
pub mod regression;

#[cfg(test)]
mod tests;

use flight_sim::{Environment, Model, SimConfig, Simulator};

use construct::TaskSpace;
use cycle::Frame;
use reference::Reference;

/// What §5.2.1 gives a creature: its base controller's reference, the egocentric frame its
/// tasks are written in and their task space.
#[derive(Debug, Clone, PartialEq)]
pub struct CreatureSkill {
    pub reference: Reference,
    pub frame: Frame,
    pub space: TaskSpace,
}

impl CreatureSkill {
    /// The luxo (hops on the floor, Y = (x, z)) or the turtle (swims, Y = (x, y, z, wx, wy,
    /// wz) in its body frame).
    pub fn of(model: &Model) -> Result<CreatureSkill, SkillError> {
        match model.name.as_str() {
            "luxo" => Ok(CreatureSkill {
                reference: Reference::luxo(model)?,
                frame: Frame::Heading,
                space: TaskSpace::Ground,
            }),
            "turtle" => Ok(CreatureSkill {
                reference: Reference::turtle(model)?,
                frame: Frame::Body,
                space: TaskSpace::Full,
            }),
            other => Err(SkillError::Creature {
                creature: other.to_string(),
                reason: "no skill reference (expected the luxo or the turtle)".to_string(),
            }),
        }
    }
}

/// A simulator of `model` in its habitat (ground, water or air) with the default settings.
pub fn habitat_simulator(model: Model) -> Simulator {
    let environment = Environment::for_habitat(model.habitat);
    Simulator::new(
        model,
        SimConfig {
            environment,
            ..SimConfig::default()
        },
    )
}

/// Errors of skill construction.
#[derive(Debug, thiserror::Error)]
pub enum SkillError {
    #[error("creature `{creature}`: {reason}")]
    Creature { creature: String, reason: String },
    #[error(transparent)]
    Cma(#[from] cma::CmaError),
}
