//! Action costs: the one range every command accepts. `bladec check` reports
//! a cost outside it where it is written, the planner's grounding refuses an
//! action whose summed cost leaves it, and `bladec validate` adds a plan's
//! costs in checked integer arithmetic, so a cost `check` accepts is one
//! `plan` plans with and `validate` totals exactly, and vice versa.
//!
//! The range is the IPC `:action-costs` one made concrete: `total-cost` is
//! only ever increased, by whole numbers from 0 to [`MAX_ACTION_COST`] per
//! action; a plan's total is a `u64`, which no plan a search can hold in
//! memory overflows (and the validator's addition is checked anyway).

use bladec_grammar::ast::AssignOp;
use bladec_grammar::{Code, Diagnostic, Span};

use crate::ir::{Domain, Effect, EffectKind, Formula, FormulaKind, FuncId, NumExpr, Problem};

/// The largest cost of one action (the sum of its `increase (total-cost)`
/// effects).
pub const MAX_ACTION_COST: u64 = u32::MAX as u64;

/// The help every out-of-range cost message carries.
pub const COST_RANGE_HELP: &str = "action costs are whole numbers from 0 to 4294967295: give `increase (total-cost)` such a value";

/// `value` as an action cost, or `None` when it is not a whole number in
/// `0..=MAX_ACTION_COST`.
pub fn action_cost(value: f64) -> Option<u32> {
    (value.is_finite() && value >= 0.0 && value.fract() == 0.0 && value <= MAX_ACTION_COST as f64).then_some(value as u32)
}

/// "action cost 1.5 is not a whole number from 0 to 4294967295".
pub fn out_of_range_message(value: f64) -> String {
    format!("action cost {value} is not a whole number from 0 to {MAX_ACTION_COST}")
}

/// The domain's `(total-cost)` function, if it declares one.
pub fn total_cost(domain: &Domain) -> Option<FuncId> {
    domain.functions.iter().position(|f| f.params.is_empty() && domain.name_of(f.name).eq_ignore_ascii_case("total-cost")).map(|i| FuncId(i as u32))
}

/// Reports costs outside the range: literal costs, the `:init` values of
/// functions an action adds to `total-cost`, `total-cost` changed other than
/// by `increase`, and `total-cost` read where a condition or value would
/// depend on it (the planner cannot search over it).
pub(crate) fn check_costs(domain: &Domain, problems: &[Problem], diags: &mut Vec<Diagnostic>) {
    let Some(tc) = total_cost(domain) else { return };
    let mut cost_functions: Vec<FuncId> = Vec::new();
    for action in &domain.actions {
        let mut literal_sum = 0.0;
        let mut literal_span = None;
        effect_costs(&action.effect, tc, &mut cost_functions, &mut literal_sum, &mut literal_span, diags);
        // Each literal may be in range while their sum is not.
        if let Some(span) = literal_span {
            if action_cost(literal_sum).is_none() && literal_sum >= 0.0 {
                diags.push(
                    Diagnostic::new(Code::NumericMisuse, span, format!("this action's costs add up to {literal_sum}, more than {MAX_ACTION_COST}"))
                        .label("the last of its cost increases")
                        .help(COST_RANGE_HELP),
                );
            }
        }
        for c in &action.preconditions {
            formula_reads(&c.formula, tc, diags);
        }
    }
    for d in &domain.derived {
        formula_reads(&d.formula, tc, diags);
    }
    for problem in problems {
        formula_reads(&problem.goal, tc, diags);
        for v in &problem.init_values {
            if v.function == tc && action_cost(v.value).is_none() {
                diags.push(
                    Diagnostic::new(Code::NumericMisuse, v.span, format!("`total-cost` starts at {}, not a whole number from 0 to {MAX_ACTION_COST}", v.value))
                        .label("the initial cost")
                        .help("start `total-cost` at 0: `(= (total-cost) 0)`"),
                );
            }
            if cost_functions.contains(&v.function) && action_cost(v.value).is_none() {
                let name = domain.name_of(domain.functions[v.function.index()].name);
                diags.push(
                    Diagnostic::new(Code::NumericMisuse, v.span, out_of_range_message(v.value))
                        .label(format!("`{name}` is an action cost (an action adds it to `total-cost`)"))
                        .help(COST_RANGE_HELP),
                );
            }
        }
    }
}

fn effect_costs(e: &Effect, tc: FuncId, cost_functions: &mut Vec<FuncId>, literal_sum: &mut f64, literal_span: &mut Option<Span>, diags: &mut Vec<Diagnostic>) {
    match &e.kind {
        EffectKind::And { args } => args.iter().for_each(|x| effect_costs(x, tc, cost_functions, literal_sum, literal_span, diags)),
        EffectKind::Forall { body, .. } => effect_costs(body, tc, cost_functions, literal_sum, literal_span, diags),
        EffectKind::When { condition, body } => {
            formula_reads(condition, tc, diags);
            effect_costs(body, tc, cost_functions, literal_sum, literal_span, diags);
        }
        EffectKind::Numeric { assign, fluent, value } if fluent.function == tc => {
            if *assign != AssignOp::Increase {
                diags.push(
                    Diagnostic::new(Code::NumericMisuse, e.span, "`total-cost` can only be increased")
                        .label("an action cost changes `total-cost` only by `increase`")
                        .help(COST_RANGE_HELP),
                );
                return;
            }
            if reads(value, tc) {
                diags.push(read_error(e.span));
                return;
            }
            match literal(value) {
                Some(v) if action_cost(v).is_none() => diags.push(
                    Diagnostic::new(Code::NumericMisuse, value_span(value).unwrap_or(e.span), out_of_range_message(v)).label("this cost").help(COST_RANGE_HELP),
                ),
                Some(v) => {
                    *literal_sum += v;
                    *literal_span = Some(e.span);
                }
                None => collect_functions(value, cost_functions),
            }
        }
        EffectKind::Numeric { value, .. } => {
            if reads(value, tc) {
                diags.push(read_error(e.span));
            }
        }
        EffectKind::Add { .. } | EffectKind::Delete { .. } | EffectKind::Invalid => {}
    }
}

fn read_error(span: Span) -> Diagnostic {
    Diagnostic::new(Code::NumericMisuse, span, "`total-cost` is read here")
        .label("action costs can be increased, not read")
        .help("use `(increase (total-cost) N)` in effects and `(:metric minimize (total-cost))`; keep other quantities in their own functions")
}

/// A number written as such (`5`, `-1`).
fn literal(e: &NumExpr) -> Option<f64> {
    match e {
        NumExpr::Number { value, .. } => Some(*value),
        NumExpr::Neg { arg, .. } => literal(arg).map(|v| -v),
        _ => None,
    }
}

fn value_span(e: &NumExpr) -> Option<Span> {
    match e {
        NumExpr::Number { span, .. } | NumExpr::Neg { span, .. } => Some(*span),
        _ => None,
    }
}

/// The functions a cost expression adds (`(road-length ?a ?b)`).
fn collect_functions(e: &NumExpr, out: &mut Vec<FuncId>) {
    match e {
        NumExpr::Fluent { fluent } if !out.contains(&fluent.function) => out.push(fluent.function),
        NumExpr::Binary { left, right, .. } => {
            collect_functions(left, out);
            collect_functions(right, out);
        }
        NumExpr::Neg { arg, .. } => collect_functions(arg, out),
        NumExpr::Number { .. } | NumExpr::Fluent { .. } | NumExpr::Invalid { .. } => {}
    }
}

fn reads(e: &NumExpr, tc: FuncId) -> bool {
    match e {
        NumExpr::Fluent { fluent } => fluent.function == tc,
        NumExpr::Binary { left, right, .. } => reads(left, tc) || reads(right, tc),
        NumExpr::Neg { arg, .. } => reads(arg, tc),
        NumExpr::Number { .. } | NumExpr::Invalid { .. } => false,
    }
}

fn formula_reads(f: &Formula, tc: FuncId, diags: &mut Vec<Diagnostic>) {
    match &f.kind {
        FormulaKind::And { args } | FormulaKind::Or { args } => args.iter().for_each(|a| formula_reads(a, tc, diags)),
        FormulaKind::Not { arg } => formula_reads(arg, tc, diags),
        FormulaKind::Imply { premise, conclusion } => {
            formula_reads(premise, tc, diags);
            formula_reads(conclusion, tc, diags);
        }
        FormulaKind::Exists { body, .. } | FormulaKind::Forall { body, .. } => formula_reads(body, tc, diags),
        FormulaKind::Compare { left, right, .. } => {
            if reads(left, tc) || reads(right, tc) {
                diags.push(read_error(f.span));
            }
        }
        FormulaKind::Atom { .. } | FormulaKind::Equal { .. } | FormulaKind::Invalid => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_range_is_whole_numbers_up_to_u32_max() {
        assert_eq!(action_cost(0.0), Some(0));
        assert_eq!(action_cost(4294967295.0), Some(u32::MAX));
        for bad in [-1.0, 0.5, 4294967296.0, f64::NAN, f64::INFINITY, 9007199254740993.0] {
            assert_eq!(action_cost(bad), None, "{bad}");
        }
    }
}
