//! The batch's planners, lent to rayon's threads one task or pair at a time.

use std::sync::Arc;

use crate::lattice::Lattice;
use crate::search::Planner;

/// The batch's planners, lent to whichever of rayon's threads takes the next task or pair (so
/// the threads share the work however unevenly it is split), and given back when dropped.
pub(super) struct PlannerPool<'a> {
    pub(super) lattice: &'a Arc<Lattice>,
    pub(super) free: std::sync::Mutex<&'a mut Vec<Planner>>,
}

/// A planner lent by a [`PlannerPool`].
pub(super) struct LentPlanner<'p, 'a> {
    pub(super) pool: &'p PlannerPool<'a>,
    pub(super) planner: Option<Planner>,
}

impl<'a> PlannerPool<'a> {
    pub(super) fn new(lattice: &'a Arc<Lattice>, planners: &'a mut Vec<Planner>) -> Self {
        Self {
            lattice,
            free: std::sync::Mutex::new(planners),
        }
    }

    /// A free planner, or a new one when every planner is lent (kept by the pool after).
    pub(super) fn take(&self) -> LentPlanner<'_, 'a> {
        let planner = self
            .free
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .pop()
            .unwrap_or_else(|| Planner::shared(Arc::clone(self.lattice)));
        LentPlanner {
            pool: self,
            planner: Some(planner),
        }
    }
}

impl std::ops::Deref for LentPlanner<'_, '_> {
    type Target = Planner;
    fn deref(&self) -> &Planner {
        self.planner
            .as_ref()
            .expect("a lent planner is held until it is dropped")
    }
}

impl std::ops::DerefMut for LentPlanner<'_, '_> {
    fn deref_mut(&mut self) -> &mut Planner {
        self.planner
            .as_mut()
            .expect("a lent planner is held until it is dropped")
    }
}

impl Drop for LentPlanner<'_, '_> {
    fn drop(&mut self) {
        if let Some(p) = self.planner.take() {
            self.pool
                .free
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .push(p);
        }
    }
}
