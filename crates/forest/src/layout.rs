//! The compact node layout that fitted forests are queried and stored in.
//!
//! Every tree's internal nodes are 16-byte [`Node`]s in depth-first preorder in one forest-wide
//! array, the child with more training weight visited first, so that child, when internal, is the
//! next node (the likelier path down stays in the same cache lines). A child reference is a `u32`: either the index of an internal node or
//! `LEAF | v` with `v` a row of the forest's value table (`n_outputs` `f64`s per row). The value
//! table starts with the training targets, which the many leaves holding a single distinct sample
//! share instead of storing a copy, followed by the means of the leaves holding several.
//!
//! Node 0 is a sentinel, `x[0] <= +∞` going to itself both ways: a walk that has reached its leaf
//! parks there, so several walks advance in lock-step without a branch per step.

use serde::{Deserialize, Serialize};

/// The tag bit of a child reference that points at a leaf value row.
pub(crate) const LEAF: u32 = 1 << 31;

/// The largest internal-node index or value row a reference can hold.
pub(crate) const MAX_INDEX: usize = (LEAF - 1) as usize;

/// An internal node: `x[feature] as f32 <= threshold` goes to `left`, otherwise to `right`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[repr(C)]
pub(crate) struct Node {
    pub(crate) threshold: f32,
    pub(crate) feature: u32,
    pub(crate) left: u32,
    pub(crate) right: u32,
}

impl Node {
    /// The sentinel at index 0.
    pub(crate) const SENTINEL: Node = Node {
        threshold: f32::INFINITY,
        feature: 0,
        left: 0,
        right: 0,
    };

    /// The child reference that `row` goes to.
    #[inline(always)]
    pub(crate) fn child(&self, row: &[f64]) -> u32 {
        if (row[self.feature as usize] as f32) <= self.threshold {
            self.left
        } else {
            self.right
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn node_is_sixteen_bytes() {
        assert_eq!(std::mem::size_of::<Node>(), 16);
    }

    #[test]
    fn child_compares_in_single_precision() {
        let n = Node {
            threshold: 0.7f32,
            feature: 0,
            left: 1,
            right: 2,
        };
        // 0.7f64 is above 0.7f32 as a double, but equal once cast, so it goes left.
        assert!(0.7f64 > f64::from(0.7f32));
        assert_eq!(n.child(&[0.7]), 1);
        assert_eq!(n.child(&[0.71]), 2);
    }
}
