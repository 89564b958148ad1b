//! The domain as learning needs it: its name, a vocabulary over it alone
//! (no problem objects), and its predicates' signature (arity, and whether
//! some behavior changes it).

use crate::classifier::Signature;
use crate::error::LearnError;
use bladec_runtime::Vocabulary;

/// The domain's name, from its source.
pub fn name(domain_src: &str) -> Result<String, LearnError> {
    let a = bladec_compiler::check(bladec_compiler::Input { file: bladec_compiler::FileId(0), text: domain_src }, &[]);
    if a.error_count() > 0 {
        let first = a.diagnostics.iter().find(|d| d.is_error()).map(|d| d.message.clone()).unwrap_or_default();
        return Err(LearnError::new(format!("the domain has errors (first: {first})")).help("run `bladec check DOMAIN` for all of them"));
    }
    let d = a.domain.ok_or_else(|| LearnError::new("the domain file defines no domain"))?;
    Ok(d.name_of(d.name).to_string())
}

/// A vocabulary of the domain with an empty problem (manifest checks that
/// need no objects).
pub fn vocabulary(domain_src: &str) -> Result<Vocabulary, LearnError> {
    let stub = format!("(define (problem domain-only) (:domain {}) (:goal (and)))", name(domain_src)?);
    Ok(Vocabulary::load(domain_src, &stub)?)
}

/// Every predicate: lowercase name -> (arity, fluent).
pub fn signature(domain_src: &str) -> Result<Signature, LearnError> {
    let vocab = vocabulary(domain_src)?;
    let fluent = bladec_planner::ground::changed_predicates(&vocab.domain);
    Ok((0..vocab.domain.predicates.len())
        .map(|i| (vocab.predicate_name(bladec_compiler::ir::PredId(i as u32)), (vocab.domain.predicates[i].params.len(), fluent[i])))
        .collect())
}
