//! Training samples of a diffusion policy: for a frame of a policy segment,
//! the observation history before it and the chunk of actions from it, with
//! the paper's three changes that let learned policies chain, each
//! switchable for the ablation:
//!
//! 1. **History from before the segment** (`history_from_before`): history
//!    slots before the segment's first frame are observations drawn at
//!    random from a window of frames before it (what the previous behavior
//!    left), instead of the first frame repeated. At run time a policy's
//!    first history is whatever came before it.
//! 2. **Starts sampled more often** (`start_bias`): a share of the samples
//!    starts within the first chunk of a segment chosen uniformly, so that
//!    every segment's start (a different arm position each time) is seen
//!    as often as the long middles; otherwise frames are drawn uniformly.
//! 3. **Zero-action padding** (`end_padding`): actions past the segment's
//!    end are the no-op (no end-effector motion, the finger width held) and
//!    marked done, and the segment's last frame is a sample of its own, so
//!    the policy learns to stop and its done head learns when. Without it,
//!    chunks past the end repeat the last action (the original diffusion
//!    policy's padding) and nothing marks an end: such a policy runs until
//!    the executor's step budget stops it.

use crate::data::{BehaviorData, SegmentData, COMMAND_SIZE};
use bladec_planner::rng::SplitMix64;
use serde::Serialize;

/// The three chaining changes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Chaining {
    pub history_from_before: bool,
    pub start_bias: bool,
    pub end_padding: bool,
}

impl Chaining {
    pub const ALL: Chaining = Chaining { history_from_before: true, start_bias: true, end_padding: true };
}

/// The shapes of a sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct WindowSpec {
    pub history: usize,
    pub chunk: usize,
    /// Frames before a segment that its first history is drawn from.
    pub before: u32,
    /// The share of samples that start near a segment's start (change 2).
    pub start_share: f64,
    /// Command values held, not zeroed, in the no-op (absolute ones: the
    /// finger width).
    pub held: [bool; COMMAND_SIZE],
}

impl Default for WindowSpec {
    fn default() -> Self {
        WindowSpec { history: 2, chunk: 16, before: 16, start_share: 0.3, held: [false, false, false, false, true] }
    }
}

/// A batch: `obs` is `B x history x obs_size`, `actions` `B x chunk x
/// COMMAND_SIZE` (raw commands), `done` `B x chunk`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batch {
    pub size: usize,
    pub obs: Vec<f32>,
    pub actions: Vec<f32>,
    pub done: Vec<f32>,
}

/// Which frames of which segments are samples, and how to draw them.
#[derive(Clone, Debug)]
pub struct Sampler<'a> {
    data: &'a BehaviorData,
    segments: Vec<usize>,
    spec: WindowSpec,
    chaining: Chaining,
    /// Cumulative sample counts per segment (for uniform frames).
    cumulative: Vec<u64>,
}

impl<'a> Sampler<'a> {
    /// Samples of `data`'s segments `segments` (indices).
    pub fn new(data: &'a BehaviorData, segments: Vec<usize>, spec: WindowSpec, chaining: Chaining) -> Self {
        let mut cumulative = Vec::with_capacity(segments.len());
        let mut total = 0;
        for &s in &segments {
            total += Self::count(&data.segments[s], chaining);
            cumulative.push(total);
        }
        Sampler { data, segments, spec, chaining, cumulative }
    }

    /// Sample frames of a segment: `start..end`, and `end` with padding.
    fn count(s: &SegmentData, chaining: Chaining) -> u64 {
        (s.end - s.start) as u64 + u64::from(chaining.end_padding)
    }

    /// Samples per epoch: every sample frame once.
    pub fn len(&self) -> u64 {
        self.cumulative.last().copied().unwrap_or(0)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every sample frame as `(segment index into data, frame)`, in order.
    pub fn frames(&self) -> Vec<(usize, u32)> {
        let mut out = Vec::new();
        for &s in &self.segments {
            let seg = &self.data.segments[s];
            out.extend((seg.start..seg.start + Self::count(seg, self.chaining) as u32).map(|f| (s, f)));
        }
        out
    }

    /// A random sample frame, with the start bias when it is on.
    pub fn draw(&self, rng: &mut SplitMix64) -> (usize, u32) {
        if self.chaining.start_bias && rng.next_f64() < self.spec.start_share {
            let s = self.segments[rng.below(self.segments.len())];
            let seg = &self.data.segments[s];
            let n = (Self::count(seg, self.chaining) as usize).min(self.spec.chunk).max(1);
            return (s, seg.start + rng.below(n) as u32);
        }
        let k = rng.next_u64() % self.len().max(1);
        let i = self.cumulative.partition_point(|&c| c <= k);
        let s = self.segments[i];
        let before = if i == 0 { 0 } else { self.cumulative[i - 1] };
        (s, self.data.segments[s].start + (k - before) as u32)
    }

    /// Appends the sample of `frame` in segment `s` to `batch`.
    pub fn push(&self, batch: &mut Batch, s: usize, frame: u32, rng: &mut SplitMix64) {
        let seg = &self.data.segments[s];
        let d = self.data.obs_size;
        let h = self.spec.history as u32;
        // History frames, oldest first.
        let mut drawn: Vec<u32> = Vec::new();
        for k in (0..h).rev() {
            match frame.checked_sub(k).filter(|&f| f >= seg.start) {
                Some(f) => drawn.push(f),
                None if self.chaining.history_from_before && seg.start > seg.first => {
                    let lo = seg.start.saturating_sub(self.spec.before).max(seg.first);
                    drawn.push(lo + rng.below((seg.start - lo) as usize) as u32);
                }
                None => drawn.push(seg.start),
            }
        }
        // Drawn history stays in time order.
        let before_start = drawn.iter().take_while(|&&f| f < seg.start).count();
        drawn[..before_start].sort_unstable();
        for f in drawn {
            batch.obs.extend_from_slice(seg.obs_at(f, d));
        }
        let last = seg.action_at(seg.end - 1).to_vec();
        for k in 0..self.spec.chunk as u32 {
            let f = frame + k;
            if f < seg.end {
                batch.actions.extend_from_slice(seg.action_at(f));
                batch.done.push(0.0);
            } else if self.chaining.end_padding {
                batch.actions.extend(last.iter().zip(self.spec.held).map(|(&v, held)| if held { v } else { 0.0 }));
                batch.done.push(1.0);
            } else {
                batch.actions.extend_from_slice(&last);
                batch.done.push(0.0);
            }
        }
        batch.size += 1;
    }

    /// A batch of `n` random samples.
    pub fn batch(&self, n: usize, rng: &mut SplitMix64) -> Batch {
        let mut b = Batch::default();
        for _ in 0..n {
            let (s, f) = self.draw(rng);
            self.push(&mut b, s, f, rng);
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One segment of frames 10..=14 (obs = the frame number, kept from
    /// frame 4), commands `[f, 0, 0, 0, 0.05]` at frames 10..14.
    fn data() -> BehaviorData {
        let seg = SegmentData {
            demo: "d".into(),
            first: 4,
            start: 10,
            end: 14,
            obs: (4..=14).map(|f| f as f32).collect(),
            actions: (10..14).flat_map(|f| [f as f32, 0.0, 0.0, 0.0, 0.05]).collect(),
        };
        BehaviorData { behavior: "b".into(), fields: vec![("x".into(), 1)], obs_size: 1, segments: vec![seg] }
    }

    fn spec() -> WindowSpec {
        WindowSpec { history: 2, chunk: 3, before: 4, start_share: 0.5, held: [false, false, false, false, true] }
    }

    #[test]
    fn history_before_the_start_is_drawn_from_the_window_or_repeats_the_start() {
        let d = data();
        let mut rng = SplitMix64::new(1);
        let on = Sampler::new(&d, vec![0], spec(), Chaining::ALL);
        let mut seen = std::collections::BTreeSet::new();
        for _ in 0..200 {
            let mut b = Batch::default();
            on.push(&mut b, 0, 10, &mut rng);
            assert_eq!(b.obs[1], 10.0, "the current observation is last");
            seen.insert(b.obs[0] as u32);
        }
        assert_eq!(seen, (6..10).collect(), "frames from the 4 before the start");
        let off = Sampler::new(&d, vec![0], spec(), Chaining { history_from_before: false, ..Chaining::ALL });
        let mut b = Batch::default();
        off.push(&mut b, 0, 10, &mut rng);
        assert_eq!(b.obs, vec![10.0, 10.0]);
        let mut b = Batch::default();
        on.push(&mut b, 0, 12, &mut rng);
        assert_eq!(b.obs, vec![11.0, 12.0], "inside the segment history is the real past");
    }

    #[test]
    fn chunks_past_the_end_are_no_ops_marked_done_or_repeat_the_last_action() {
        let d = data();
        let mut rng = SplitMix64::new(1);
        let on = Sampler::new(&d, vec![0], spec(), Chaining::ALL);
        let mut b = Batch::default();
        on.push(&mut b, 0, 13, &mut rng);
        assert_eq!(b.actions, vec![13.0, 0.0, 0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.05]);
        assert_eq!(b.done, vec![0.0, 1.0, 1.0]);
        assert_eq!(on.len(), 5, "frames 10..=14: the last one is all padding");
        let off = Sampler::new(&d, vec![0], spec(), Chaining { end_padding: false, ..Chaining::ALL });
        let mut b = Batch::default();
        off.push(&mut b, 0, 13, &mut rng);
        assert_eq!(b.actions[5..10], [13.0, 0.0, 0.0, 0.0, 0.05]);
        assert_eq!(b.done, vec![0.0; 3]);
        assert_eq!(off.len(), 4);
    }

    #[test]
    fn start_bias_draws_the_first_chunk_more_often() {
        let d = data();
        let mut rng = SplitMix64::new(3);
        let mut share = |chaining| {
            let s = Sampler::new(&d, vec![0], spec(), chaining);
            (0..4000).filter(|_| s.draw(&mut SplitMix64::new(rng.next_u64())).1 < 13).count() as f64 / 4000.0
        };
        let (on, off) = (share(Chaining::ALL), share(Chaining { start_bias: false, ..Chaining::ALL }));
        assert!((off - 0.6).abs() < 0.04, "uniform over 5 frames: {off}");
        assert!((on - 0.8).abs() < 0.04, "half the draws in the first 3 frames: {on}");
    }
}
