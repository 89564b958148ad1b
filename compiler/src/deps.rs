//! The behavior dependency graph: an edge A -> B when some effect of A can
//! make a precondition literal of B true (same predicate and polarity, and
//! argument types that can overlap). These are the orderings the paper
//! credits the LLM with getting right (lift before place, open the drawer
//! before placing inside); `bladec graph` draws them.

use crate::ir::*;
use crate::types::TypeTable;
use petgraph::graph::{DiGraph, NodeIndex};

/// Why B depends on A: the predicate, its polarity, and whether B needs it
/// at level 1 (planned over) or only at a higher level (checked in the now).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Dependency {
    pub predicate: PredId,
    pub positive: bool,
    pub level: u32,
}

pub type DependencyGraph = DiGraph<ActionId, Vec<Dependency>>;

/// (atom, polarity) of every literal an effect can make true.
pub(crate) fn achieved<'e>(e: &'e Effect, out: &mut Vec<(&'e Atom, bool)>) {
    match &e.kind {
        EffectKind::And { args } => args.iter().for_each(|x| achieved(x, out)),
        EffectKind::Add { atom } => out.push((atom, true)),
        EffectKind::Delete { atom } => out.push((atom, false)),
        EffectKind::Forall { body, .. } | EffectKind::When { body, .. } => achieved(body, out),
        EffectKind::Numeric { .. } | EffectKind::Invalid => {}
    }
}

/// (atom, polarity) of every literal a formula needs, by NNF polarity.
pub(crate) fn required<'f>(f: &'f Formula, positive: bool, out: &mut Vec<(&'f Atom, bool)>) {
    match &f.kind {
        FormulaKind::And { args } | FormulaKind::Or { args } => args.iter().for_each(|x| required(x, positive, out)),
        FormulaKind::Not { arg } => required(arg, !positive, out),
        FormulaKind::Imply { premise, conclusion } => {
            required(premise, !positive, out);
            required(conclusion, positive, out);
        }
        FormulaKind::Exists { body, .. } | FormulaKind::Forall { body, .. } => required(body, positive, out),
        FormulaKind::Atom { atom } => out.push((atom, positive)),
        FormulaKind::Equal { .. } | FormulaKind::Compare { .. } | FormulaKind::Invalid => {}
    }
}

fn term_types<'a>(d: &'a Domain, a: &'a ActionDef, t: Term) -> &'a [TypeId] {
    match t {
        Term::Var(v) => &a.vars[v.index()].types,
        Term::Object(o) => &d.constants[o.index()].types,
    }
}

pub fn dependency_graph(d: &Domain) -> DependencyGraph {
    let types = TypeTable::new(&d.types);
    let mut g = DependencyGraph::new();
    let nodes: Vec<NodeIndex> = (0..d.actions.len()).map(|i| g.add_node(ActionId(i as u32))).collect();
    let effects: Vec<Vec<(&Atom, bool)>> = d
        .actions
        .iter()
        .map(|a| {
            let mut v = Vec::new();
            achieved(&a.effect, &mut v);
            v
        })
        .collect();
    for (bi, b) in d.actions.iter().enumerate() {
        let mut needs = Vec::new();
        for c in &b.preconditions {
            let mut lits = Vec::new();
            required(&c.formula, true, &mut lits);
            needs.extend(lits.into_iter().map(|(atom, pos)| (atom, pos, c.level)));
        }
        for (ai, a) in d.actions.iter().enumerate() {
            if ai == bi {
                continue;
            }
            let mut why: Vec<Dependency> = Vec::new();
            for &(need, pos, level) in &needs {
                let supplies = effects[ai].iter().any(|&(eff, epos)| {
                    eff.predicate == need.predicate
                        && epos == pos
                        && eff.args.iter().zip(&need.args).all(|(&x, &y)| types.compatible(term_types(d, a, x), term_types(d, b, y)))
                });
                let dep = Dependency { predicate: need.predicate, positive: pos, level };
                if supplies && !why.iter().any(|w| w.predicate == dep.predicate && w.positive == dep.positive) {
                    why.push(dep);
                }
            }
            if !why.is_empty() {
                g.add_edge(nodes[ai], nodes[bi], why);
            }
        }
    }
    g
}

/// Graphviz DOT: solid edges for level-1 needs, dashed for higher levels.
pub fn to_dot(d: &Domain, g: &DependencyGraph) -> String {
    let escape = |s: &str| s.replace('\\', "\\\\").replace('"', "\\\"");
    let quote = |s: &str| format!("\"{}\"", escape(s));
    let mut out = format!(
        "digraph {} {{\n  rankdir=LR;\n  node [shape=box, style=rounded, fontname=\"Helvetica\"];\n  edge [fontname=\"Helvetica\", fontsize=10];\n",
        quote(d.name_of(d.name))
    );
    for n in g.node_indices() {
        let a = &d.actions[g[n].index()];
        let shape = a.body.as_ref().and_then(|b| b.shape.clone()).map(|s| format!("\\nbody {s}")).unwrap_or_default();
        out.push_str(&format!("  n{} [label=\"{}{shape}\"];\n", n.index(), escape(d.name_of(a.name))));
    }
    for e in g.edge_indices() {
        let Some((from, to)) = g.edge_endpoints(e) else { continue };
        let deps = &g[e];
        let label: Vec<String> = deps
            .iter()
            .map(|x| {
                let name = d.name_of(d.predicates[x.predicate.index()].name);
                if x.positive {
                    name.to_string()
                } else {
                    format!("not {name}")
                }
            })
            .collect();
        let style = if deps.iter().all(|x| x.level >= 2) { ", style=dashed" } else { "" };
        out.push_str(&format!("  n{} -> n{} [label={}{style}];\n", from.index(), to.index(), quote(&label.join(", "))));
    }
    out.push_str("}\n");
    out
}
