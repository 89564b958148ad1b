//! How long work reports how far it is: the CLI draws a bar from these
//! calls, tests and libraries pass [`Silent`].

pub trait Progress {
    /// A new stage of `total` units (minibatch steps, frames).
    fn begin(&mut self, what: &str, total: u64);
    fn advance(&mut self, units: u64);
    /// The stage is done; `summary` says how it went.
    fn end(&mut self, summary: &str);
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;

impl Progress for Silent {
    fn begin(&mut self, _what: &str, _total: u64) {}
    fn advance(&mut self, _units: u64) {}
    fn end(&mut self, _summary: &str) {}
}
