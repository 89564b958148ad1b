//! Temporal segmentation (paper, appendix "Temporal Segmentation"):
//! proprioception rows -> contact primitives.
//!
//! Each row is classified by its gripper width: *open* at the maximum
//! width, *closed* at the minimum, *holding* in between with an object in
//! contact, and *moving* in between without contact (the fingers are
//! travelling). Runs of the three stable states are separated by moving
//! rows; a change of stable state is a gripper event: open->closed is
//! `close`, closed->open `open`, open->holding `grasp(x, y)`,
//! holding->open `place(x, y)` (x the contacted object, y its support,
//! read at the moment of contact or release). Within a stable run the arm
//! moves: `move-to(x)` with the gripper open (x the object of the next
//! event), `push(x)` closed (x the object most in contact), `move(x)`
//! holding.
//!
//! Frames are assigned as a controller produces them: frame t+1 is the
//! result of the command issued at frame t. An event therefore spans from
//! the first frame that has left the old stable state through the first
//! frame in the new one (the moving rows plus the row where the fingers
//! arrive); the arm motion of the new state starts on the frame after.
//! Frame 0, produced by no command, belongs to the run it is in. This is
//! the definition in `docs/demos.md` that `bladec sim demos` logs by.

use super::format::{DemoError, PrimitiveCall};
use super::proprio::ProprioRow;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Thresholds {
    /// The fully open width; default: the level of the widest rows (the
    /// median of the rows within 10% of the range below the largest width,
    /// then of those within 10% of that median, so that noisy readings do
    /// not move it).
    pub open_width: Option<f64>,
    /// The fully closed width; default 0 (a parallel gripper closed on
    /// nothing), or, if the stream goes below 0 (a sensor offset or
    /// noise), the level of the narrowest rows, taken like the open one.
    /// It is not taken from the stream's narrowest rows otherwise: a
    /// stream that never closes empty would then read every grasp as a push.
    pub closed_width: Option<f64>,
    /// How near a width must be to count as fully open or closed; default
    /// 5% of the range between the two, or four standard deviations of the
    /// open rows' widths (a robust estimate) if the sensor is noisier.
    pub tolerance: Option<f64>,
    /// A stable run shorter than this many rows is treated as moving (noise).
    pub min_rows: usize,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds { open_width: None, closed_width: None, tolerance: None, min_rows: 1 }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Grip {
    Open,
    Closed,
    Holding,
    Moving,
}

/// A maximal run of one stable state over rows `from..=to`.
#[derive(Clone, Copy, Debug)]
struct Run {
    grip: Grip,
    from: usize,
    to: usize,
}

pub fn segment(rows: &[ProprioRow], th: &Thresholds) -> Result<Vec<PrimitiveCall>, DemoError> {
    if rows.is_empty() {
        return Ok(Vec::new());
    }
    let widths: Vec<f64> = rows.iter().map(|r| r.gripper_width).collect();
    let widest = widths.iter().copied().fold(f64::MIN, f64::max);
    let narrowest = widths.iter().copied().fold(f64::MAX, f64::min);
    let band = (widest - narrowest.min(0.0)) * 0.1;
    // The rows near an extreme are cut off on one side only, so their
    // median leans inward; a second pass centred on it does not.
    let refine = |m: f64| level(&widths, |w| (w - m).abs() <= band);
    let (open_level, open_sigma) = refine(level(&widths, |w| w >= widest - band).0);
    let max = th.open_width.unwrap_or(open_level);
    let min = th.closed_width.unwrap_or_else(|| if narrowest < 0.0 { refine(level(&widths, |w| w <= narrowest + band).0).0 } else { 0.0 });
    if min > max {
        return Err(DemoError::new("closed_width", format!("the closed width {min} is above the open width {max}")).expected("closed width <= open width"));
    }
    let tol = th.tolerance.unwrap_or(((max - min) * 0.05).max(4.0 * open_sigma));
    let grips: Vec<Grip> = rows
        .iter()
        .map(|r| {
            if r.gripper_width >= max - tol {
                Grip::Open
            } else if r.gripper_width <= min + tol {
                Grip::Closed
            } else if !r.contact.is_empty() {
                Grip::Holding
            } else {
                Grip::Moving
            }
        })
        .collect();

    // Stable runs, noise dropped, neighbours of the same state merged.
    let mut runs: Vec<Run> = Vec::new();
    let mut i = 0;
    while i < grips.len() {
        let mut j = i;
        while j + 1 < grips.len() && grips[j + 1] == grips[i] {
            j += 1;
        }
        if grips[i] != Grip::Moving && j + 1 - i >= th.min_rows.max(1) {
            match runs.last_mut() {
                Some(last) if last.grip == grips[i] => last.to = j,
                _ => runs.push(Run { grip: grips[i], from: i, to: j }),
            }
        }
        i = j + 1;
    }

    let t = |k: usize| rows[k].t;
    let mut out: Vec<PrimitiveCall> = Vec::new();
    let call = |name: &str, args: Vec<String>, from: usize, to: usize| PrimitiveCall { name: name.into(), args, start: t(from), end: t(to) };
    // Events: between runs k and k+1, over the moving rows between them and
    // the first row of run k+1, where the fingers arrive.
    let mut events: Vec<Vec<PrimitiveCall>> = Vec::new();
    let mut starts: Vec<usize> = runs.iter().map(|r| r.from).collect();
    for k in 0..runs.len().saturating_sub(1) {
        let (a, b) = (runs[k], runs[k + 1]);
        let (from, to) = (a.to + 1, b.from);
        starts[k + 1] = b.from + 1;
        let contact_in = |lo: usize, hi: usize| rows[lo..=hi].iter().find(|r| !r.contact.is_empty()).map(|r| r.contact.clone());
        let support_of = |x: &str, lo: usize, hi: usize, last: bool| {
            let mut it = rows[lo..=hi].iter().filter(|r| r.contact == x && !r.support.is_empty());
            let r = if last { it.next_back() } else { it.next() };
            r.map(|r| r.support.clone())
        };
        let grasp = |from: usize, to: usize| {
            let x = contact_in(from, b.to.min(to.max(b.from))).or_else(|| contact_in(b.from, b.to)).unwrap_or_default();
            let y = support_of(&x, from, b.to, false).unwrap_or_default();
            call("grasp", args(&[x, y]), from, to)
        };
        let place = |from: usize, to: usize| {
            let x = rows[a.from..=a.to].iter().rev().find(|r| !r.contact.is_empty()).map(|r| r.contact.clone()).unwrap_or_default();
            let y = support_of(&x, a.from, to, true).unwrap_or_default();
            call("place", args(&[x, y]), from, to)
        };
        let ev = match (a.grip, b.grip) {
            (Grip::Open, Grip::Closed) => vec![call("close", vec![], from, to)],
            (Grip::Closed, Grip::Open) => vec![call("open", vec![], from, to)],
            (Grip::Open, Grip::Holding) => vec![grasp(from, to)],
            (Grip::Holding, Grip::Open) => vec![place(from, to)],
            // The object slipped and the fingers closed on nothing.
            (Grip::Holding, Grip::Closed) => vec![place(from, to.saturating_sub(1).max(from)), call("close", vec![], to, to)],
            // Re-grasp without a visible opening.
            (Grip::Closed, Grip::Holding) => vec![call("open", vec![], from, from), grasp((from + 1).min(to), to)],
            _ => vec![],
        };
        events.push(ev);
    }
    for (k, run) in runs.iter().enumerate() {
        let from = starts[k];
        if from <= run.to {
            let prim = match run.grip {
                Grip::Open => {
                    // Towards the object of the next event: what is grasped, or pushed next.
                    let next = events.get(k).and_then(|ev| ev.first()).and_then(|p| match p.name.as_str() {
                        "grasp" => p.args.first().cloned(),
                        "close" => runs.get(k + 1).and_then(|r| most_contacted(&rows[r.from..=r.to])),
                        _ => None,
                    });
                    call("move-to", next.into_iter().collect(), from, run.to)
                }
                Grip::Closed => call("push", most_contacted(&rows[from..=run.to]).into_iter().collect(), from, run.to),
                Grip::Holding => call("move", most_contacted(&rows[from..=run.to]).into_iter().collect(), from, run.to),
                Grip::Moving => continue,
            };
            out.push(prim);
        }
        if let Some(ev) = events.get(k) {
            out.extend(ev.iter().cloned());
        }
    }
    Ok(out)
}

/// The median of the widths `near` selects, and their spread as a
/// standard deviation estimated from the median absolute deviation.
fn level(widths: &[f64], near: impl Fn(f64) -> bool) -> (f64, f64) {
    let mut w: Vec<f64> = widths.iter().copied().filter(|&w| near(w)).collect();
    if w.is_empty() {
        return (0.0, 0.0);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            (v[n / 2 - 1] + v[n / 2]) / 2.0
        }
    };
    let m = median(&mut w);
    let mut dev: Vec<f64> = w.iter().map(|x| (x - m).abs()).collect();
    (m, 1.4826 * median(&mut dev))
}

/// Leaves out trailing unknown (empty) arguments.
fn args(a: &[String]) -> Vec<String> {
    let n = a.iter().rposition(|s| !s.is_empty()).map_or(0, |i| i + 1);
    a[..n].to_vec()
}

fn most_contacted(rows: &[ProprioRow]) -> Option<String> {
    let mut counts: Vec<(&str, usize)> = Vec::new();
    for r in rows.iter().filter(|r| !r.contact.is_empty()) {
        match counts.iter_mut().find(|(c, _)| *c == r.contact) {
            Some((_, n)) => *n += 1,
            None => counts.push((&r.contact, 1)),
        }
    }
    // The first most frequent, for a deterministic answer.
    let best = counts.iter().map(|(_, n)| *n).max()?;
    counts.iter().find(|(_, n)| *n == best).map(|(c, _)| c.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: u32, w: f64, contact: &str, support: &str) -> ProprioRow {
        ProprioRow { t, gripper_width: w, contact: contact.into(), support: support.into() }
    }

    fn names(p: &[PrimitiveCall]) -> Vec<String> {
        p.iter().map(|p| format!("{}@{}-{}", p.text(), p.start, p.end)).collect()
    }

    #[test]
    fn pick_and_place_then_push() {
        let mut rows = Vec::new();
        let mut t = 0;
        let mut add = |n: usize, w: f64, c: &str, s: &str| {
            for _ in 0..n {
                rows.push(row(t, w, c, s));
                t += 1;
            }
        };
        // Each event ends on the first row of the state it reaches.
        add(3, 0.08, "", ""); // 0-2 move-to
        add(2, 0.05, "", ""); // 3-4 closing: grasp 3-5
        add(4, 0.04, "red-block", "table"); // 5-8 holding: move 6-8
        add(1, 0.06, "", ""); // 9 opening: place 9-10
        add(2, 0.08, "", ""); // 10-11 open: move-to 11
        add(1, 0.03, "", ""); // 12 closing: close 12-13
        add(3, 0.0, "drawer", ""); // 13-15 closed: push 14-15
        add(1, 0.04, "", ""); // 16 opening: open 16-17
        add(2, 0.08, "", ""); // 17-18 open: move-to 18
        let p = segment(&rows, &Thresholds::default()).expect("segments");
        assert_eq!(
            names(&p),
            [
                "(move-to red-block)@0-2",
                "(grasp red-block table)@3-5",
                "(move red-block)@6-8",
                "(place red-block table)@9-10",
                "(move-to drawer)@11-11",
                "(close)@12-13",
                "(push drawer)@14-15",
                "(open)@16-17",
                "(move-to)@18-18"
            ]
        );
    }

    #[test]
    fn the_default_levels_hold_under_sensor_noise() {
        // A push and a pick-and-place, 6 rows per state, then the same with
        // up to +-3 mm of reading noise: with the stream's largest width as
        // the open level, some open rows would read as moving.
        let mut clean = Vec::new();
        let plan: &[(usize, f64, &str)] = &[
            (6, 0.08, ""),
            (1, 0.04, ""),
            (6, 0.0, "drawer"),
            (1, 0.04, ""),
            (6, 0.08, ""),
            (2, 0.05, ""),
            (6, 0.02, "red-block"),
            (2, 0.05, ""),
            (6, 0.08, ""),
        ];
        for &(n, w, c) in plan {
            for _ in 0..n {
                clean.push(row(clean.len() as u32, w, c, ""));
            }
        }
        let noisy: Vec<ProprioRow> =
            clean.iter().map(|r| ProprioRow { gripper_width: r.gripper_width + 0.003 * (((r.t * 7919) % 13) as f64 / 6.0 - 1.0), ..r.clone() }).collect();
        let want = names(&segment(&clean, &Thresholds::default()).expect("segments"));
        assert_eq!(want.len(), 9, "{want:?}");
        assert_eq!(names(&segment(&noisy, &Thresholds::default()).expect("segments")), want);
        // The extremes as levels, with 5% of their range, split the runs.
        let (lo, hi) = noisy.iter().fold((f64::MAX, f64::MIN), |(lo, hi), r| (lo.min(r.gripper_width), hi.max(r.gripper_width)));
        let extremes = Thresholds { open_width: Some(hi), closed_width: Some(lo), tolerance: Some((hi - lo) * 0.05), min_rows: 1 };
        assert_ne!(names(&segment(&noisy, &extremes).expect("segments")), want);
    }

    #[test]
    fn events_without_transition_rows_take_the_first_frame_and_noise_is_dropped() {
        let rows = vec![
            row(0, 1.0, "", ""),
            row(1, 1.0, "", ""),
            row(2, 0.0, "", ""),
            row(3, 1.0, "", ""),
            row(4, 0.0, "", ""),
            row(5, 0.0, "lightbulb", ""),
            row(6, 1.0, "", ""),
        ];
        let th = Thresholds { min_rows: 2, ..Thresholds::default() };
        let p = segment(&rows, &th).expect("segments");
        // The closed row 2, the open row 3 and the final open row are
        // single-row noise: rows 2-3 become the closing movement, which
        // ends on the first closed row.
        assert_eq!(names(&p), ["(move-to lightbulb)@0-1", "(close)@2-4", "(push lightbulb)@5-5"]);
    }
}
