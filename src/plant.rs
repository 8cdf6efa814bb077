//! The plant a simulation drives, and a simulation on either: the thesis' two-link robot
//! ([`crate::robot`], the default) or a modal plant of measured modes ([`crate::modal`]).
//! `POST /api/simulate`, `cmdshape simulate --request` and the job that runs it take one
//! [`Simulation`], read by [`Simulation::from_json`]: `plant.kind` picks the request type,
//! and each type's derive checks its own `plant` (the robot's takes only `kind`).

use serde::{Deserialize, Serialize};

use crate::limits::FieldError;
use crate::modal::ModalSimulationRequest;
use crate::robot::{OneMachine, SimulationRequest, StatedRatios};
use crate::shaping::{DesignRequest, MotorTrajectory};

/// The move a simulation drives its plant with: exactly one of its request's `design` and
/// `trajectory`.
pub(crate) enum Move<'a> {
    Design(&'a DesignRequest),
    Trajectory(&'a MotorTrajectory),
}

impl<'a> Move<'a> {
    /// The one of `design` and `trajectory` given; `trajectory_is` names a trajectory in the
    /// error when both or neither are.
    pub(crate) fn chosen(
        design: Option<&'a DesignRequest>,
        trajectory: Option<&'a MotorTrajectory>,
        trajectory_is: &str,
    ) -> Result<Self, FieldError> {
        match (design, trajectory) {
            (Some(d), None) => Ok(Move::Design(d)),
            (None, Some(t)) => Ok(Move::Trajectory(t)),
            (given, _) => Err(FieldError::Rule {
                field: "design".into(),
                message: crate::limits::one_of(
                    &[
                        ("design", "a design request"),
                        ("trajectory", trajectory_is),
                    ],
                    if given.is_some() {
                        &["design", "trajectory"]
                    } else {
                        &[]
                    },
                ),
            }),
        }
    }
}

crate::named::named_enum! {
    /// Which plant a simulation drives, `plant.kind` of a request.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
    #[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
    pub enum Plant {
        /// The thesis robot: its parameters are the request's `robot`, `controller` and
        /// `simulation`.
        Robot = "robot",
        /// N damped modes, the request's `plant.modes`, `plant.damping` and `plant.gains`.
        Modal = "modal",
    }
}

crate::named::named_enum! {
    /// `plant.kind` of a robot simulation: always `robot`.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    #[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
    pub enum RobotKind {
        Robot = "robot",
    }
}

/// A robot simulation's `plant`: the kind alone, as the robot's parameters are the
/// request's `robot`, `controller` and `simulation` sections.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RobotPlant {
    pub kind: RobotKind,
}

/// A simulation of a move on one of the plants.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(untagged)]
pub enum Simulation {
    /// No `plant`, or `plant.kind` robot.
    Robot(Box<SimulationRequest>),
    /// `plant.kind` modal.
    Modal(Box<ModalSimulationRequest>),
}

/// The part of a request that picks its type: `plant.kind`, and nothing else read.
#[derive(Deserialize)]
#[serde(rename = "SimulationRequest")]
struct Head {
    #[serde(default)]
    plant: Option<Kind>,
}

#[derive(Deserialize)]
#[serde(rename = "Plant")]
struct Kind {
    kind: Plant,
}

impl Simulation {
    /// The request a parsed JSON body is: `plant.kind` (absent: the robot) picks the type,
    /// whose derive then reads the body once; the robot's design and robot share one belt
    /// ratio ([`OneMachine`]). An error carries the path of the field at fault
    /// (`plant.kind`, `plant.modes[0]`, `simulation.duration`).
    pub fn from_json(
        body: serde_json::Value,
    ) -> Result<Simulation, serde_path_to_error::Error<serde_json::Error>> {
        let head: Head = serde_path_to_error::deserialize(&body)?;
        Ok(match head.plant.map_or(Plant::Robot, |p| p.kind) {
            Plant::Robot => {
                let stated = StatedRatios::of(&body);
                let mut req: SimulationRequest = serde_path_to_error::deserialize(body)?;
                req.share_belt_ratio(&stated);
                Simulation::Robot(Box::new(req))
            }
            Plant::Modal => Simulation::Modal(Box::new(serde_path_to_error::deserialize(body)?)),
        })
    }

    /// The plant the simulation drives.
    pub fn plant(&self) -> Plant {
        match self {
            Simulation::Robot(_) => Plant::Robot,
            Simulation::Modal(_) => Plant::Modal,
        }
    }
}
