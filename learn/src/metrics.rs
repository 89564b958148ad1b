//! Binary classification counts and the scores made from them. Precision,
//! recall and F1 are of the positive class; a score whose denominator is
//! zero is 0 (no positives predicted, or none to find), which is how the
//! paper's ablation treats a classifier that never fires.

use serde::Serialize;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    pub tp: u64,
    pub fp: u64,
    pub fn_: u64,
    pub tn: u64,
}

impl Counts {
    pub fn add(&mut self, predicted: bool, truth: bool) {
        match (predicted, truth) {
            (true, true) => self.tp += 1,
            (true, false) => self.fp += 1,
            (false, true) => self.fn_ += 1,
            (false, false) => self.tn += 1,
        }
    }

    pub fn merge(&mut self, o: &Counts) {
        self.tp += o.tp;
        self.fp += o.fp;
        self.fn_ += o.fn_;
        self.tn += o.tn;
    }

    pub fn total(&self) -> u64 {
        self.tp + self.fp + self.fn_ + self.tn
    }

    pub fn precision(&self) -> f64 {
        ratio(self.tp, self.tp + self.fp)
    }

    pub fn recall(&self) -> f64 {
        ratio(self.tp, self.tp + self.fn_)
    }

    pub fn f1(&self) -> f64 {
        ratio(2 * self.tp, 2 * self.tp + self.fp + self.fn_)
    }

    pub fn accuracy(&self) -> f64 {
        ratio(self.tp + self.tn, self.total())
    }

    pub fn scores(&self) -> Scores {
        Scores { tp: self.tp, fp: self.fp, fn_: self.fn_, tn: self.tn, precision: round(self.precision()), recall: round(self.recall()), f1: round(self.f1()) }
    }
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 {
        0.0
    } else {
        a as f64 / b as f64
    }
}

/// Four decimals: reports stay readable and reproducible.
fn round(x: f64) -> f64 {
    (x * 1e4).round() / 1e4
}

/// Counts with their scores, as `report.json` and `bladec score` print them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Scores {
    pub tp: u64,
    pub fp: u64,
    #[serde(rename = "fn")]
    pub fn_: u64,
    pub tn: u64,
    pub precision: f64,
    pub recall: f64,
    pub f1: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scores_follow_their_definitions() {
        let mut c = Counts::default();
        for (p, t) in [(true, true), (true, true), (true, false), (false, true), (false, false)] {
            c.add(p, t);
        }
        let s = c.scores();
        assert_eq!((s.tp, s.fp, s.fn_, s.tn), (2, 1, 1, 1));
        assert_eq!((s.precision, s.recall, s.f1), (0.6667, 0.6667, 0.6667));
        assert_eq!(Counts::default().scores().f1, 0.0, "nothing to find and nothing found scores 0");
        assert_eq!(serde_json::to_value(s).expect("json")["fn"], 1);
    }
}
