//! Checks a behavior's `:body` against the primitive library: each step is a
//! known primitive with at most its arguments, the sequence can be run by the
//! gripper automaton, and it matches one of the legal body shapes with
//! consistent arguments.

use crate::intern::Interner;
use crate::ir::{BodyDef, PrimitiveLib, ShapeDef, Step, Term};
use crate::resolve::{Place, Resolver, Scope};
use bladec_grammar::ast;
use bladec_grammar::suggest::closest;
use bladec_grammar::{Code, Diagnostic, Span};

/// `(then (grasp ?x ?y) (move ?x))` for messages.
pub fn shape_text(lib: &PrimitiveLib, shape: &ShapeDef, symbols: &Interner) -> String {
    let steps: Vec<String> = shape
        .steps
        .iter()
        .map(|(p, vars)| {
            let mut s = format!("({}", symbols.resolve(lib.primitives[p.index()].name));
            for v in vars {
                s.push(' ');
                s.push_str(symbols.resolve(shape.var_names[*v as usize]));
            }
            s.push(')');
            s
        })
        .collect();
    format!("(then {})", steps.join(" "))
}

fn state_list(lib: &PrimitiveLib, symbols: &Interner, states: impl Iterator<Item = usize>) -> String {
    let names: Vec<String> = states.map(|s| format!("`{}`", symbols.resolve(lib.states[s]))).collect();
    match names.len() {
        0 => "no state".into(),
        1 => names[0].clone(),
        _ => format!("{} or {}", names[..names.len() - 1].join(", "), names[names.len() - 1]),
    }
}

pub(crate) fn check_body(r: &mut Resolver, scope: &mut Scope, lib: &PrimitiveLib, body: &ast::Body, behavior: &str) -> BodyDef {
    let mut steps = Vec::new();
    let mut all_known = true;
    for s in &body.steps {
        let sym = r.symbols.get(&s.name.text);
        let Some(pid) = lib.primitives.iter().position(|p| Some(p.name) == sym) else {
            all_known = false;
            let names: Vec<&str> = lib.primitives.iter().map(|p| r.symbols.resolve(p.name)).collect();
            let mut d =
                Diagnostic::new(Code::UnknownPrimitive, s.name.span, format!("unknown contact primitive `{}`", s.name.text)).label("not a contact primitive");
            let all = names.join(", ");
            if let Some(c) = closest(&s.name.text, names.iter().copied()) {
                let c = c.to_string();
                d = d.help(format!("did you mean `{c}`? The primitives are {all}")).suggest(s.name.span, c);
            } else {
                d = d.help(format!("a body is a sequence of contact primitives: {all}"));
            }
            r.diags.push(d);
            for a in &s.args {
                r.term(scope, a, Place::Precondition(1));
            }
            continue;
        };
        let prim = &lib.primitives[pid];
        let arity = prim.params.len();
        let mut args = Vec::new();
        for a in s.args.iter().take(arity) {
            if let Some(t) = r.term(scope, a, Place::Precondition(1)) {
                args.push(t);
            }
        }
        let pname = r.symbols.resolve(prim.name).to_string();
        let sig: Vec<&str> = prim.params.iter().map(|p| r.symbols.resolve(*p)).collect();
        let sig = if sig.is_empty() { format!("({pname})") } else { format!("({pname} {})", sig.join(" ")) };
        if s.args.len() > arity {
            let extra = s.args[arity].span().to(s.args[s.args.len() - 1].span());
            r.diags.push(
                Diagnostic::new(
                    Code::PrimitiveArity,
                    extra,
                    format!("`{pname}` takes {arity} argument{} but {} were given", if arity == 1 { "" } else { "s" }, s.args.len()),
                )
                .label("extra arguments")
                .with_label(prim.span, format!("declared as `{sig}`"))
                .help(format!("write `{sig}`")),
            );
        } else if s.args.len() < arity {
            let missing: Vec<&str> = prim.params[s.args.len()..].iter().map(|p| r.symbols.resolve(*p)).collect();
            r.diags.push(
                Diagnostic::new(
                    Code::OmittedArgument,
                    s.span,
                    format!("`{pname}` is missing argument{} `{}`", if missing.len() == 1 { "" } else { "s" }, missing.join(" ")),
                )
                .label(format!("`{pname}` is declared as `{sig}`"))
                .help("the paper allows leaving arguments out, but then segmentation and verification cannot tie this step to an object"),
            );
        }
        steps.push(Step { primitive: crate::ir::PrimId(pid as u32), args, span: s.span });
    }
    let mut def = BodyDef { steps, shape: None, span: body.span };
    if !all_known || def.steps.is_empty() {
        return def;
    }
    if !gripper_ok(r, lib, &def, &body.steps) {
        return def;
    }
    def.shape = match_shape(r, scope, lib, &def, &body.steps, behavior);
    def
}

/// Runs the gripper automaton from every possible start state.
fn gripper_ok(r: &mut Resolver, lib: &PrimitiveLib, def: &BodyDef, src: &[ast::Step]) -> bool {
    let all: u64 = if lib.states.len() >= 64 { u64::MAX } else { (1u64 << lib.states.len()) - 1 };
    let mut current = all;
    for (i, step) in def.steps.iter().enumerate() {
        let prim = &lib.primitives[step.primitive.index()];
        let from = prim.from.iter().fold(0u64, |m, s| m | (1 << s.index()));
        if current & from == 0 {
            let name = r.symbols.resolve(prim.name).to_string();
            let needs = state_list(lib, r.symbols, prim.from.iter().map(|s| s.index()));
            let mut d = Diagnostic::new(Code::GripperViolation, src[i].span, format!("`{name}` cannot come here: it needs the gripper {needs}"))
                .label(format!("`{name}` needs the gripper {needs}"));
            if i > 0 {
                let prev = &lib.primitives[def.steps[i - 1].primitive.index()];
                let prev_name = r.symbols.resolve(prev.name).to_string();
                let after = r.symbols.resolve(lib.states[prev.to.index()]).to_string();
                d.message = format!("`{name}` cannot follow `{prev_name}`");
                d = d.with_label(src[i - 1].span, format!("after `{prev_name}` the gripper is `{after}`"));
                // Name a primitive that would bridge the two states, if one exists.
                let bridge = lib.primitives.iter().find(|p| p.from.contains(&prev.to) && from & (1 << p.to.index()) != 0);
                let hint = match bridge {
                    Some(b) => format!(
                        "after `{prev_name}` the gripper is `{after}`, but `{name}` needs it {needs}; insert `({}{})` between them, or split the behavior",
                        r.symbols.resolve(b.name),
                        if b.params.is_empty() { "" } else { " ..." }
                    ),
                    None => format!("after `{prev_name}` the gripper is `{after}`, but `{name}` needs it {needs}"),
                };
                d = d.help(hint);
            }
            r.diags.push(d);
            return false;
        }
        current = 1 << prim.to.index();
    }
    true
}

fn term_text(r: &Resolver, scope: &Scope, t: Term) -> String {
    match t {
        Term::Var(v) => r.symbols.resolve(scope.vars[v.index()].name).to_string(),
        Term::Object(o) => r.symbols.resolve(r.t.objects[o.index()].name).to_string(),
    }
}

fn match_shape(r: &mut Resolver, scope: &Scope, lib: &PrimitiveLib, def: &BodyDef, src: &[ast::Step], behavior: &str) -> Option<String> {
    // (shape, conflicting arg span, shape var, first binding span)
    let mut near_miss: Option<(&ShapeDef, Span, String, Span, String, String)> = None;
    for shape in &lib.shapes {
        let same_primitives = shape.steps.len() == def.steps.len() && shape.steps.iter().zip(&def.steps).all(|((p, _), s)| *p == s.primitive);
        if !same_primitives {
            continue;
        }
        let mut bound: Vec<Option<(Term, Span)>> = vec![None; shape.var_names.len()];
        let mut conflict = None;
        'steps: for (j, (_, vars)) in shape.steps.iter().enumerate() {
            for (k, &v) in vars.iter().enumerate() {
                let (Some(&arg), Some(ast_arg)) = (def.steps[j].args.get(k), src[j].args.get(k)) else { continue };
                match bound[v as usize] {
                    Some((t, first)) if t != arg => {
                        conflict = Some((
                            ast_arg.span(),
                            r.symbols.resolve(shape.var_names[v as usize]).to_string(),
                            first,
                            term_text(r, scope, t),
                            term_text(r, scope, arg),
                        ));
                        break 'steps;
                    }
                    Some(_) => {}
                    None => bound[v as usize] = Some((arg, ast_arg.span())),
                }
            }
        }
        match conflict {
            None => return Some(shape.name.clone()),
            Some((span, var, first, was, now)) => {
                if near_miss.is_none() {
                    near_miss = Some((shape, span, var, first, was, now));
                }
            }
        }
    }
    let body_span = src[0].span.to(src[src.len() - 1].span);
    let d = match near_miss {
        Some((shape, span, var, first, was, now)) => {
            let sname = shape.name.clone();
            let text = shape_text(lib, shape, r.symbols);
            Diagnostic::new(Code::IllegalBodyShape, span, format!("the body of `{behavior}` has the primitives of shape {sname} but not its arguments"))
                .label(format!("`{now}` here must be `{was}`"))
                .with_label(first, format!("`{was}` is bound here, as `{var}` of shape {sname}"))
                .with_label(shape.span, format!("shape {sname} is declared here"))
                .help(format!("in shape {sname}, {text}, every `{var}` is the same object"))
        }
        None => {
            let listing: Vec<String> = lib.shapes.iter().map(|s| format!("{}. {}", s.name, shape_text(lib, s, r.symbols))).collect();
            Diagnostic::new(Code::IllegalBodyShape, body_span, format!("the body of `{behavior}` matches none of the legal body shapes"))
                .label("not a legal combination of primitives")
                .help(format!("the legal bodies are: {}", listing.join("; ")))
        }
    };
    r.diags.push(d);
    None
}
