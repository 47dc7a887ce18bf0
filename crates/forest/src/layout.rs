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
//!
//! That is the stored layout (model files hold it). A forest of at most 256 features is walked in
//! [`Block`]s instead: two levels of a tree in 32 bytes, built from the nodes after fitting or
//! loading and turned back into them to save, so that one load decides two levels of a path and a
//! path takes half as many dependent memory accesses.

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

/// Two levels of a tree in 32 bytes (half a cache line): a split, its two children's splits, and
/// the four grandchild references (block indices or `LEAF | row`).
///
/// A child that is a leaf is a pseudo split (threshold +∞, feature 0) whose two grandchild
/// references are both that leaf. `flags` keeps what turning the blocks back into nodes needs:
/// bit `s` set when split `s`'s right child comes first in the nodes' preorder, bits 3 and 4 when
/// the left or right child is a leaf. Block 0 is the sentinel: every way leads back to it.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct Block {
    /// Thresholds of the top split and of its left and right children.
    pub(crate) thresholds: [f32; 3],
    /// Their features.
    pub(crate) features: [u8; 3],
    /// Preorder and leaf-child flags.
    pub(crate) flags: u8,
    /// Grandchildren: left-left, left-right, right-left, right-right.
    pub(crate) refs: [u32; 4],
}

/// `Block::flags`: the left / right child of the top split is a leaf.
const LEFT_LEAF: u8 = 1 << 3;
const RIGHT_LEAF: u8 = 1 << 4;

/// The most features a forest walked in blocks may have (feature indices are bytes).
pub(crate) const BLOCK_FEATURES: usize = 256;

impl Block {
    /// The sentinel at index 0.
    pub(crate) const SENTINEL: Block = Block {
        thresholds: [f32::INFINITY; 3],
        features: [0; 3],
        flags: 0,
        refs: [0; 4],
    };

    /// Whether the top split's left (`side` 0) or right (1) child is a leaf (its reference is
    /// then `refs[2 * side]`).
    pub(crate) fn child_is_leaf(&self, side: usize) -> bool {
        self.flags & if side == 0 { LEFT_LEAF } else { RIGHT_LEAF } != 0
    }

    /// The grandchild reference a row goes to; `goes_left(feature, threshold)` compares.
    #[inline(always)]
    pub(crate) fn child(&self, goes_left: impl Fn(usize, f32) -> bool) -> u32 {
        let right = usize::from(!goes_left(
            usize::from(self.features[0]),
            self.thresholds[0],
        ));
        let s = 1 + right;
        let right2 = usize::from(!goes_left(
            usize::from(self.features[s]),
            self.thresholds[s],
        ));
        self.refs[2 * right + right2]
    }
}

/// Blocks walked instead of `nodes`: `(blocks, roots)` with the roots as block references, or
/// `None` when the forest has more than [`BLOCK_FEATURES`] features or its nodes are not in the
/// preorder that fitting produces (the blocks must give the same nodes back, byte for byte).
pub(crate) fn to_blocks(
    nodes: &[Node],
    roots: &[u32],
    n_features: usize,
) -> Option<(Vec<Block>, Vec<u32>)> {
    if n_features > BLOCK_FEATURES || nodes.len() >= MAX_INDEX {
        return None;
    }
    let mut blocks = vec![Block::SENTINEL];
    let mut block_roots = Vec::with_capacity(roots.len());
    let mut stack = Vec::new();
    for &root in roots {
        if root & LEAF != 0 {
            block_roots.push(root);
            continue;
        }
        block_roots.push(blocks.len() as u32);
        blocks.push(Block::SENTINEL);
        stack.push((root, blocks.len() - 1));
        while let Some((w, b)) = stack.pop() {
            let n = nodes[w as usize];
            let mut block = Block {
                thresholds: [n.threshold, f32::INFINITY, f32::INFINITY],
                features: [n.feature as u8, 0, 0],
                flags: first_is_right(w, &n),
                refs: [0; 4],
            };
            // Grandchildren that are internal become blocks, numbered in the nodes' preorder.
            let mut internal: Vec<(u32, usize)> = Vec::new();
            for (side, c) in [n.left, n.right].into_iter().enumerate() {
                if c & LEAF != 0 {
                    block.flags |= if side == 0 { LEFT_LEAF } else { RIGHT_LEAF };
                    block.refs[2 * side] = c;
                    block.refs[2 * side + 1] = c;
                    continue;
                }
                let cn = nodes[c as usize];
                block.thresholds[1 + side] = cn.threshold;
                block.features[1 + side] = cn.feature as u8;
                block.flags |= first_is_right(c, &cn) << (1 + side);
                for (k, g) in [cn.left, cn.right].into_iter().enumerate() {
                    if g & LEAF != 0 {
                        block.refs[2 * side + k] = g;
                    } else {
                        internal.push((g, 2 * side + k));
                    }
                }
            }
            internal.sort_unstable_by_key(|&(g, _)| g);
            let first_new = blocks.len();
            for (i, &(_, slot)) in internal.iter().enumerate() {
                block.refs[slot] = (first_new + i) as u32;
                blocks.push(Block::SENTINEL);
            }
            blocks[b] = block;
            for (i, &(g, _)) in internal.iter().enumerate().rev() {
                stack.push((g, first_new + i));
            }
        }
    }
    let (back_nodes, back_roots) = from_blocks(&blocks, &block_roots);
    (back_nodes == nodes && back_roots == roots).then_some((blocks, block_roots))
}

/// Bit 0 set when `n`'s right child is internal and comes first in the preorder (is `w + 1`).
fn first_is_right(w: u32, n: &Node) -> u8 {
    u8::from(n.right & LEAF == 0 && n.right == w + 1)
}

/// The nodes and node roots that `blocks` were built from (the inverse of [`to_blocks`]).
pub(crate) fn from_blocks(blocks: &[Block], block_roots: &[u32]) -> (Vec<Node>, Vec<u32>) {
    // A node to emit: block and split (0 top, 1 left child, 2 right child), and the parent's
    // child field to point at it.
    #[derive(Clone, Copy)]
    struct Task {
        block: u32,
        split: usize,
        parent: Option<(usize, bool)>,
    }
    let mut nodes = vec![Node::SENTINEL];
    let mut roots = Vec::with_capacity(block_roots.len());
    let mut stack: Vec<Task> = Vec::new();
    for &root in block_roots {
        if root & LEAF != 0 {
            roots.push(root);
            continue;
        }
        roots.push(nodes.len() as u32);
        stack.push(Task {
            block: root,
            split: 0,
            parent: None,
        });
        while let Some(t) = stack.pop() {
            let b = &blocks[t.block as usize];
            let index = nodes.len();
            if let Some((p, right)) = t.parent {
                let parent: &mut Node = &mut nodes[p];
                if right {
                    parent.right = index as u32;
                } else {
                    parent.left = index as u32;
                }
            }
            // The two children: a task for an internal one, the reference for a leaf.
            let children: [Result<Task, u32>; 2] = match t.split {
                0 => [0, 1].map(|side| {
                    if b.child_is_leaf(side) {
                        Err(b.refs[2 * side])
                    } else {
                        Ok(Task {
                            block: t.block,
                            split: 1 + side,
                            parent: Some((index, side == 1)),
                        })
                    }
                }),
                s => [0, 1].map(|k| {
                    let g = b.refs[2 * (s - 1) + k];
                    if g & LEAF != 0 {
                        Err(g)
                    } else {
                        Ok(Task {
                            block: g,
                            split: 0,
                            parent: Some((index, k == 1)),
                        })
                    }
                }),
            };
            let reference = |c: &Result<Task, u32>| *c.as_ref().err().unwrap_or(&0);
            nodes.push(Node {
                threshold: b.thresholds[t.split],
                feature: u32::from(b.features[t.split]),
                left: reference(&children[0]),
                right: reference(&children[1]),
            });
            let [left, right] = children;
            let (first, second) = if b.flags & (1 << t.split) != 0 {
                (right, left)
            } else {
                (left, right)
            };
            stack.extend(second.ok());
            stack.extend(first.ok());
        }
    }
    (nodes, roots)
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
