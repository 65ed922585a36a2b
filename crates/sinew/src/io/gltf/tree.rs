//! The node tree of a glTF document, checked: one parent per node, no cycle, bounded depth.

use super::GltfError;
use super::trs::node_place;
use std::collections::HashSet;
use std::path::Path;

/// Each node's parent and depth; a node listed as its own child or as the child of two nodes,
/// a cycle, or a tree deeper than [`MAX_DEPTH`](crate::model::MAX_DEPTH) is refused.
pub(super) fn node_tree(
    file: &Path,
    nodes: &[gltf::Node<'_>],
) -> Result<(Vec<Option<usize>>, Vec<usize>), GltfError> {
    let n = nodes.len();
    // The node tree: one parent per node, no cycle, bounded depth.
    let mut parent: Vec<Option<usize>> = vec![None; n];
    for node in nodes {
        for c in node.children() {
            let ci = c.index();
            if ci == node.index() {
                return Err(GltfError::invalid(
                    file.to_path_buf(),
                    &node_place(node),
                    "lists itself as a child (a cycle in the node tree)",
                ));
            }
            if let Some(p) = parent[ci] {
                return Err(GltfError::invalid(
                    file.to_path_buf(),
                    &node_place(&nodes[ci]),
                    format!(
                        "is a child of nodes[{p}] and of nodes[{}]; glTF nodes form a tree (one parent each)",
                        node.index()
                    ),
                ));
            }
            parent[ci] = Some(node.index());
        }
    }
    // Depths, each walk up stopped past MAX_DEPTH (so n nodes cost at most n * MAX_DEPTH steps);
    // a walk that goes that far is on a cycle or too deep, told apart once.
    let mut depth: Vec<usize> = vec![0; n];
    for i in 0..n {
        let mut d = 0;
        let mut k = i;
        while let Some(p) = parent[k] {
            d += 1;
            k = p;
            if d + 1 > crate::model::MAX_DEPTH {
                break;
            }
        }
        if d + 1 > crate::model::MAX_DEPTH {
            let mut seen = HashSet::new();
            let mut k = i;
            let mut cycle = false;
            while let Some(p) = parent[k] {
                if !seen.insert(p) {
                    cycle = true;
                    break;
                }
                k = p;
            }
            let message = if cycle {
                "is on a cycle of the node tree (following its parents never reaches a root)"
                    .to_string()
            } else {
                format!(
                    "is more than {} levels deep in the node tree, more than supported",
                    crate::model::MAX_DEPTH
                )
            };
            return Err(GltfError::invalid(
                file.to_path_buf(),
                &node_place(&nodes[i]),
                message,
            ));
        }
        depth[i] = d;
    }
    Ok((parent, depth))
}
