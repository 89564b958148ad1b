//! The search space: every state stored once (the registry) with the node
//! that reached it first or best (parent, operator, g), so that a plan is
//! read back by walking parents.

use crate::state::{StateId, StateRegistry};
use crate::task::{OpId, Task};

pub(crate) const NO_PARENT: StateId = StateId::MAX;

#[derive(Clone, Copy, Debug)]
pub(crate) struct Node {
    pub(crate) parent: StateId,
    pub(crate) op: OpId,
    /// `u64::MAX` while no path to the state is known.
    pub(crate) g: u64,
}

pub(crate) struct Space {
    pub(crate) reg: StateRegistry,
    pub(crate) nodes: Vec<Node>,
}

impl Space {
    pub(crate) fn new(task: &Task) -> Space {
        Space { reg: StateRegistry::new(task.num_facts()), nodes: Vec::new() }
    }

    /// The id of `s`, registering it (with no path yet) if new; `true` when new.
    pub(crate) fn intern(&mut self, s: &[u64]) -> (StateId, bool) {
        let (id, new) = self.reg.insert(s);
        if new {
            self.nodes.push(Node { parent: NO_PARENT, op: OpId(0), g: u64::MAX });
        }
        (id, new)
    }

    #[inline]
    pub(crate) fn state(&self, id: StateId) -> &[u64] {
        self.reg.get(id)
    }

    pub(crate) fn len(&self) -> usize {
        self.reg.len()
    }

    /// The operators from the initial state to `id`.
    pub(crate) fn path(&self, mut id: StateId) -> Vec<OpId> {
        let mut ops = Vec::new();
        while self.nodes[id as usize].parent != NO_PARENT {
            ops.push(self.nodes[id as usize].op);
            id = self.nodes[id as usize].parent;
        }
        ops.reverse();
        ops
    }

    /// Bytes held by the registry and the node table.
    pub(crate) fn bytes(&self) -> usize {
        self.reg.bytes() + self.nodes.capacity() * std::mem::size_of::<Node>()
    }
}
