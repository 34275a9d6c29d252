//! The map and lattice a trial plans on, loaded once from its configuration and shared by the
//! trials of an experiment.

use std::sync::Arc;

use anyhow::Result;
use learner::QpShape;
use planner::{CostMap, Lattice};

use crate::config::TrialConfig;
use crate::exit::input;

/// The map and lattice of a configuration, loaded once and shared by trials.
#[derive(Clone)]
pub struct World {
    /// The cost map.
    pub map: Arc<CostMap>,
    /// Its lattice under the configuration's primitive set.
    pub lattice: Arc<Lattice>,
}

impl World {
    /// Load the map of `config`.
    pub fn load(config: &TrialConfig) -> Result<Self> {
        let (map, set) = config.world().load().map_err(input)?;
        let lattice = Lattice::build(&map, &set);
        Ok(Self {
            map: Arc::new(map),
            lattice: Arc::new(lattice),
        })
    }

    /// The learner's problem shape.
    pub fn shape(&self) -> QpShape {
        QpShape {
            width: self.map.width(),
            height: self.map.height(),
            primitives: self.lattice.primitives().len(),
        }
    }
}
