//! The names of one grounded world: a domain and a problem's objects, with
//! atoms printed as `(pred arg ...)` (lowercase, single spaces, the format
//! of demo traces and `bladec verify`) and parsed back.

use crate::behavior::AtomSet;
use crate::error::RuntimeError;
use bladec_compiler::ir::{Domain, ObjectId, PredId, Problem, TypeId};
use bladec_compiler::types::TypeTable;
use bladec_grammar::ast::PredicateKind;
use bladec_planner::task::AtomKey;
use std::collections::HashMap;

/// The domain and problem the runtime works in, with name lookups.
#[derive(Clone, Debug)]
pub struct Vocabulary {
    pub domain: Domain,
    pub problem: Problem,
    types: TypeTable,
    pred_by_name: HashMap<String, PredId>,
    object_by_name: HashMap<String, ObjectId>,
}

impl Vocabulary {
    pub fn new(domain: Domain, problem: Problem) -> Self {
        let types = TypeTable::new(&domain.types);
        let pred_by_name = domain.predicates.iter().enumerate().map(|(i, p)| (domain.name_of(p.name).to_ascii_lowercase(), PredId(i as u32))).collect();
        let object_by_name =
            problem.objects.iter().enumerate().map(|(i, o)| (problem.symbols.resolve(o.name).to_ascii_lowercase(), ObjectId(i as u32))).collect();
        Vocabulary { domain, problem, types, pred_by_name, object_by_name }
    }

    pub fn predicate(&self, name: &str) -> Option<PredId> {
        self.pred_by_name.get(&name.to_ascii_lowercase()).copied()
    }

    pub fn object(&self, name: &str) -> Option<ObjectId> {
        self.object_by_name.get(&name.to_ascii_lowercase()).copied()
    }

    pub fn predicate_name(&self, p: PredId) -> String {
        self.domain.name_of(self.domain.predicates[p.index()].name).to_ascii_lowercase()
    }

    pub fn object_name(&self, o: ObjectId) -> String {
        self.problem.symbols.resolve(self.problem.objects[o.index()].name).to_ascii_lowercase()
    }

    pub fn action_name(&self, a: bladec_compiler::ir::ActionId) -> String {
        self.domain.name_of(self.domain.actions[a.index()].name).to_ascii_lowercase()
    }

    pub fn kind(&self, p: PredId) -> PredicateKind {
        self.domain.predicates[p.index()].kind
    }

    pub fn num_objects(&self) -> usize {
        self.problem.objects.len()
    }

    /// Whether `o` is a value of one of `types` (a union).
    pub fn object_has_type(&self, o: ObjectId, types: &[TypeId]) -> bool {
        self.problem.objects[o.index()].types.iter().any(|&ot| types.iter().any(|&t| self.types.is_subtype(ot, t)))
    }

    /// `(pred a b)`.
    pub fn atom_text(&self, atom: &AtomKey) -> String {
        let mut s = format!("({}", self.predicate_name(atom.predicate));
        for &a in atom.args.iter() {
            s.push(' ');
            s.push_str(&self.object_name(a));
        }
        s.push(')');
        s
    }

    /// `(not (pred a))` for a false literal.
    pub fn literal_text(&self, atom: &AtomKey, positive: bool) -> String {
        if positive {
            self.atom_text(atom)
        } else {
            format!("(not {})", self.atom_text(atom))
        }
    }

    /// Parses `(pred a b)` against this world; the error says what is
    /// wrong: an unknown name (with "did you mean"), the wrong number of
    /// arguments, or an argument of a type the predicate's parameter cannot
    /// take (such an atom could never be true, so a script editing it would
    /// silently do nothing).
    pub fn parse_atom(&self, text: &str) -> Result<AtomKey, String> {
        let t = text.trim();
        let inner = t.strip_prefix('(').and_then(|s| s.strip_suffix(')')).ok_or_else(|| format!("`{t}` is not an atom: expected `(predicate arg ...)`"))?;
        let mut words = inner.split_whitespace();
        let pname = words.next().ok_or_else(|| format!("`{t}` has no predicate name"))?;
        let predicate = self.predicate(pname).ok_or_else(|| {
            let names = self.domain.predicates.iter().map(|p| self.domain.name_of(p.name));
            format!("unknown predicate `{pname}` in `{t}`{}", did_you_mean(pname, names))
        })?;
        let mut args = Vec::new();
        for w in words {
            let o = self.object(w).ok_or_else(|| {
                let names = self.problem.objects.iter().map(|o| self.problem.symbols.resolve(o.name));
                format!("unknown object `{w}` in `{t}`{}", did_you_mean(w, names))
            })?;
            args.push(o);
        }
        let params = &self.domain.predicates[predicate.index()].params;
        if args.len() != params.len() {
            return Err(format!("`{pname}` takes {} argument(s), `{t}` gives {}", params.len(), args.len()));
        }
        for (i, (&o, param)) in args.iter().zip(params).enumerate() {
            if !self.object_has_type(o, &param.types) {
                let ty = |ts: &[TypeId]| {
                    ts.iter().map(|t| self.domain.name_of(self.domain.types[t.index()].name).to_ascii_lowercase()).collect::<Vec<_>>().join(" or ")
                };
                return Err(format!(
                    "argument {} of `{t}`: `{}` is of type {}, but `{pname}` takes {} there, so the atom could never hold",
                    i + 1,
                    self.object_name(o),
                    ty(&self.problem.objects[o.index()].types),
                    ty(&param.types)
                ));
            }
        }
        Ok(AtomKey::new(predicate, args))
    }

    /// The objects of a union of types.
    pub fn objects_of(&self, types: &[TypeId]) -> Vec<ObjectId> {
        (0..self.num_objects() as u32).map(ObjectId).filter(|&o| self.object_has_type(o, types)).collect()
    }

    /// Every well-typed ground atom of predicate `p`.
    pub fn atoms_of(&self, p: PredId) -> Vec<AtomKey> {
        let params = &self.domain.predicates[p.index()].params;
        let mut out = vec![Vec::new()];
        for param in params {
            let objs = self.objects_of(&param.types);
            out = out
                .into_iter()
                .flat_map(|prefix: Vec<ObjectId>| {
                    objs.iter().map(move |&o| {
                        let mut v = prefix.clone();
                        v.push(o);
                        v
                    })
                })
                .collect();
        }
        out.into_iter().map(|args| AtomKey::new(p, args)).collect()
    }

    /// The unary visibility predicates (`(:visibility-predicates (is-visible ?x))`).
    pub fn visibility_predicates(&self) -> Vec<PredId> {
        (0..self.domain.predicates.len() as u32)
            .map(PredId)
            .filter(|&p| self.kind(p) == PredicateKind::Visibility && self.domain.predicates[p.index()].params.len() == 1)
            .collect()
    }

    /// Checks a domain and a problem from source text. The error lists the
    /// first error diagnostics (`bladec check` renders them all).
    pub fn load(domain_src: &str, problem_src: &str) -> Result<Vocabulary, RuntimeError> {
        use bladec_compiler::{check, Input};
        use bladec_grammar::FileId;
        let analysis = check(Input { file: FileId(0), text: domain_src }, &[Input { file: FileId(1), text: problem_src }]);
        if analysis.error_count() > 0 {
            let msgs: Vec<String> = analysis.diagnostics.iter().filter(|d| d.is_error()).take(3).map(|d| d.message.clone()).collect();
            return Err(RuntimeError::Invalid(format!("the domain or problem has errors: {}", msgs.join("; "))));
        }
        match (analysis.domain, analysis.problems.into_iter().next()) {
            (Some(d), Some(p)) => Ok(Vocabulary::new(d, p)),
            _ => Err(RuntimeError::Invalid("expected a domain and a problem".into())),
        }
    }

    /// The problem's `:init` as atoms (the robot's initial belief).
    pub fn initial_atoms(&self) -> AtomSet {
        self.problem.init.iter().map(AtomKey::from).collect()
    }

    /// The `:init` of another problem over the same domain and objects
    /// (a task's true initial state, `truth/taskN.bpddl`) in this world's ids.
    pub fn atoms_of_problem(&self, other: &Vocabulary) -> Result<AtomSet, RuntimeError> {
        let mut out = AtomSet::new();
        for atom in other.initial_atoms() {
            let text = other.atom_text(&atom);
            out.insert(self.parse_atom(&text).map_err(|e| RuntimeError::Invalid(format!("the true state's atom {text} does not fit the problem: {e}")))?);
        }
        Ok(out)
    }

    /// The problem with `atoms` as its initial state.
    pub fn problem_with_init(&self, atoms: &AtomSet) -> Problem {
        let mut p = self.problem.clone();
        p.init = atoms.iter().map(AtomKey::to_ground_atom).collect();
        p
    }

    /// Whether the problem's goal holds when exactly `atoms` are true.
    pub fn goal_holds(&self, atoms: &AtomSet) -> bool {
        crate::formula::eval(&self.problem.goal, &self.problem.goal_vars, self, atoms).unwrap_or(false)
    }
}

/// "; did you mean `x`?" when a candidate is close to `name`, else nothing.
pub(crate) fn did_you_mean<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> String {
    bladec_grammar::suggest::closest(name, candidates).map(|s| format!("; did you mean `{}`?", s.to_ascii_lowercase())).unwrap_or_default()
}
