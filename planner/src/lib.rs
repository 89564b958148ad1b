//! `bladec-planner`: planning over the compiler's typed IR. Floor 3: it may
//! depend on `bladec-compiler` and `bladec-grammar`, never on the runtime
//! or the CLI. It does no IO.
//!
//! - `validate` checks a plan against the *lifted* IR (independent of the
//!   grounded tables, so planner bugs cannot hide behind shared code).

pub mod validate;
