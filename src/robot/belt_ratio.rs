//! The belt ratio, stated once (docs/api.md *One belt ratio*). A design turns its link
//! displacements into motor angles by its `gear_ratio`; the robot turns motor angles back
//! into link angles by its own. In a request that carries both they are one machine, so a
//! side that leaves `gear_ratio` out takes the side that states it. Both stated and
//! different stays a refusal (the simulation's check names the design's field); neither
//! stated, both keep the default.
//!
//! Whether a side states the ratio is read from the request's JSON ([`StatedRatios`]), as
//! the parsed request holds its default in a field left out.

use serde::Deserialize;
use serde::de::IgnoredAny;

use super::limits::GEAR_RATIO;
use super::params::RobotParams;
use crate::shaping::DesignRequest;

/// Which sections of a JSON request state `gear_ratio`: `design`, each of `designs`, and
/// `robot`.
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub struct StatedRatios {
    design: Option<Section>,
    designs: Option<Vec<Section>>,
    robot: Option<Section>,
}

/// A section's `gear_ratio`, and nothing else read.
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
struct Section {
    gear_ratio: Option<IgnoredAny>,
}

impl Section {
    fn states(section: Option<&Section>) -> bool {
        section.is_some_and(|s| s.gear_ratio.is_some())
    }
}

impl StatedRatios {
    /// The sections of `body` that state `gear_ratio`. A body the request's own parse
    /// refuses never gets here; one of another shape states none.
    pub fn of(body: &serde_json::Value) -> StatedRatios {
        StatedRatios::deserialize(body).unwrap_or_default()
    }

    /// As [`StatedRatios::of`], from the body's bytes.
    pub fn read(bytes: &[u8]) -> StatedRatios {
        serde_json::from_slice(bytes).unwrap_or_default()
    }

    /// `design.gear_ratio` is stated.
    pub fn design(&self) -> bool {
        Section::states(self.design.as_ref())
    }

    /// `designs[i].gear_ratio` is stated.
    pub fn designs(&self, i: usize) -> bool {
        Section::states(self.designs.as_ref().and_then(|d| d.get(i)))
    }

    /// `robot.gear_ratio` is stated.
    pub fn robot(&self) -> bool {
        Section::states(self.robot.as_ref())
    }
}

/// One belt ratio for `designs` (each with whether it states its own) and `robot`: a robot
/// that states none takes the ratio its designs state, when they state one alike; then each
/// design that states none takes the robot's. A ratio out of its range is not passed on, so
/// that the check refuses it under the field that states it.
pub fn share_belt_ratio<'a>(
    designs: impl IntoIterator<Item = (&'a mut DesignRequest, bool)>,
    robot: &mut RobotParams,
    robot_states: bool,
) {
    let in_range = |r: f64| GEAR_RATIO.check_field(r).is_ok();
    let mut designs: Vec<(&mut DesignRequest, bool)> = designs.into_iter().collect();
    if !robot_states {
        let mut stated = designs
            .iter()
            .filter(|(_, s)| *s)
            .map(|(d, _)| d.gear_ratio);
        if let Some(first) = stated.next()
            && stated.all(|r| r == first)
            && in_range(first)
        {
            robot.gear_ratio = first;
        }
    }
    if in_range(robot.gear_ratio) {
        for (design, states) in &mut designs {
            if !*states {
                design.gear_ratio = robot.gear_ratio;
            }
        }
    }
}

/// A request whose design(s) and robot are one machine: each request type shares its
/// belt ratio over its own sections with [`share_belt_ratio`].
pub trait OneMachine {
    /// Share the belt ratio as `stated` (read from the request's JSON) says each side
    /// gives it.
    fn share_belt_ratio(&mut self, stated: &StatedRatios);
}

impl OneMachine for super::SimulationRequest {
    fn share_belt_ratio(&mut self, stated: &StatedRatios) {
        let design = self.design.as_mut().map(|d| (d, stated.design()));
        share_belt_ratio(design, &mut self.robot, stated.robot());
    }
}
