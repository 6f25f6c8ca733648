//! Multi-object tracking metrics as the MOT Challenge scores them: HOTA (Luiten et al., IJCV
//! 2021, with DetA, AssA, LocA and their recall/precision parts), the CLEAR MOT metrics (MOTA,
//! MOTP, ID switches, fragmentations, mostly tracked/lost; Bernardin & Stiefelhagen 2008) and
//! the identity metrics (IDF1, IDP, IDR; Ristani et al. 2016).
//!
//! Everything follows TrackEval's definitions (the MOT Challenge's official evaluator) line by
//! line, so the numbers agree with TrackEval and with the `trackers` package's `trackers.eval`,
//! which reproduces it (`bench/trackers/run.py` checks the agreement on seagrasp's output):
//!
//! * **Similarity** is the box IoU (`[left, left + width)`, no "+1 pixel").
//! * **HOTA** at each localisation threshold α ∈ {0.05, 0.10, …, 0.95} (19 values, as
//!   `np.arange(0.05, 0.99, 0.05)`): per frame, a Hungarian matching that maximises
//!   `A(gt, tr) · IoU`, where `A` is the global alignment score of the two ids over the whole
//!   sequence (`Σ_t IoU / (Σ_t IoU_row + Σ_t IoU_col − IoU)` per frame, summed, over
//!   `n_gt + n_tr − that sum`); matched pairs with IoU ≥ α − ε are TPs.
//!   `DetA = TP / (TP + FN + FP)`, `AssA = Σ_TP A_c / TP` with
//!   `A_c = TPA / (TPA + FNA + FPA)` of the pair, `HOTA = √(DetA · AssA)` per α, then every
//!   score is the mean over α.
//! * **CLEAR**: per frame a matching at IoU ≥ 0.5 that keeps the previous frame's pairs first
//!   (score `1000 · same_as_before + IoU`); an ID switch is a ground-truth object matched to a
//!   different tracker id than at its last match. `MOTA = (TP − FP − IDSW) / (TP + FN)`.
//! * **Identity**: one global min-cost matching of ground-truth ids to tracker ids (IoU ≥ 0.5
//!   counts a frame as shared), over the `(n_gt + n_tr)²` matrix with a dummy partner per id;
//!   `IDF1 = IDTP / (IDTP + ½ IDFP + ½ IDFN)`.
//! * **Over several sequences** (TrackEval's `COMBINED`): HOTA sums TP, FN, FP per α and
//!   weights AssA, AssRe, AssPr and LocA by each sequence's TP; CLEAR and Identity sum their
//!   counts ([`MotMetrics::combine`]).
//!
//! The input is [`Sequence`]: the frames' ground-truth and tracker boxes with their ids
//! ([`Sequence::from_rows`] from MOT rows). Ground-truth rows with confidence 0 (the MOT
//! Challenge's "do not consider" flag) are dropped, as TrackEval drops them.

use crate::hungarian::assign;
use crate::mot::MotRow;
use crate::types::BoxPx;
use std::collections::BTreeMap;

/// One frame's `(id, box)` pairs.
type Boxes = [(u64, BoxPx)];

/// Number of HOTA localisation thresholds.
pub const ALPHAS: usize = 19;

/// TrackEval's ε (`np.finfo(float).eps`), the slack of every threshold comparison.
const EPS: f64 = f64::EPSILON;

/// The HOTA localisation thresholds α: 0.05, 0.10, …, 0.95, computed as NumPy's
/// `arange(0.05, 0.99, 0.05)` computes them (`0.05 + k · 0.05`).
pub fn alphas() -> [f64; ALPHAS] {
    std::array::from_fn(|k| 0.05 + k as f64 * 0.05)
}

/// One sequence to score: per frame (index 0 = MOT frame 1) the ground-truth and the tracker's
/// `(id, box)` pairs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sequence {
    /// Ground truth per frame.
    pub gt: Vec<Vec<(u64, BoxPx)>>,
    /// Tracker output per frame (same length as `gt`).
    pub tracker: Vec<Vec<(u64, BoxPx)>>,
}

impl Sequence {
    /// A sequence from MOT rows. Its length is `frames`, or the last frame either file names
    /// when `None`; rows past `frames` are ignored. Ground-truth rows with confidence 0 are not
    /// ground truth (MOT's "consider" flag), as in TrackEval.
    pub fn from_rows(gt: &[MotRow], tracker: &[MotRow], frames: Option<u32>) -> Self {
        let n = frames
            .unwrap_or_else(|| gt.iter().chain(tracker).map(|r| r.frame).max().unwrap_or(0))
            as usize;
        let mut out = Self {
            gt: vec![Vec::new(); n],
            tracker: vec![Vec::new(); n],
        };
        let place = |rows: &[MotRow], dst: &mut Vec<Vec<(u64, BoxPx)>>, is_gt: bool| {
            for r in rows {
                if is_gt && r.confidence == 0.0 {
                    continue;
                }
                if let Some(f) = dst.get_mut((r.frame as usize).wrapping_sub(1)) {
                    f.push((r.id, r.bbox));
                }
            }
        };
        place(gt, &mut out.gt, true);
        place(tracker, &mut out.tracker, false);
        out
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.gt.len().max(self.tracker.len())
    }

    fn frame(&self, t: usize) -> (&Boxes, &Boxes) {
        (
            self.gt.get(t).map_or(&[][..], Vec::as_slice),
            self.tracker.get(t).map_or(&[][..], Vec::as_slice),
        )
    }
}

/// HOTA and its parts, each the mean over the 19 α; the per-α counts and scores are kept for
/// combining sequences.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Hota {
    /// Higher Order Tracking Accuracy, `mean_α √(DetA_α · AssA_α)`.
    pub hota: f64,
    /// Detection accuracy.
    pub det_a: f64,
    /// Association accuracy.
    pub ass_a: f64,
    /// Detection recall.
    pub det_re: f64,
    /// Detection precision.
    pub det_pr: f64,
    /// Association recall.
    pub ass_re: f64,
    /// Association precision.
    pub ass_pr: f64,
    /// Localisation accuracy (mean IoU of the TPs).
    pub loc_a: f64,
    /// Per α: true positives.
    pub tp: [f64; ALPHAS],
    /// Per α: false negatives.
    pub fn_: [f64; ALPHAS],
    /// Per α: false positives.
    pub fp: [f64; ALPHAS],
    /// Per α: AssA.
    pub ass_a_alpha: [f64; ALPHAS],
    /// Per α: AssRe.
    pub ass_re_alpha: [f64; ALPHAS],
    /// Per α: AssPr.
    pub ass_pr_alpha: [f64; ALPHAS],
    /// Per α: LocA.
    pub loc_a_alpha: [f64; ALPHAS],
}

impl Hota {
    /// The summary scores from the per-α counts and association scores.
    fn build(
        tp: [f64; ALPHAS],
        fn_: [f64; ALPHAS],
        fp: [f64; ALPHAS],
        ass: [[f64; ALPHAS]; 3],
        loc_a_alpha: [f64; ALPHAS],
    ) -> Self {
        let [ass_a_alpha, ass_re_alpha, ass_pr_alpha] = ass;
        let mean = |f: &dyn Fn(usize) -> f64| (0..ALPHAS).map(f).sum::<f64>() / ALPHAS as f64;
        let det_re = |a: usize| tp[a] / (tp[a] + fn_[a]).max(1.0);
        let det_pr = |a: usize| tp[a] / (tp[a] + fp[a]).max(1.0);
        let det_a = |a: usize| tp[a] / (tp[a] + fn_[a] + fp[a]).max(1.0);
        Self {
            hota: mean(&|a| (det_a(a) * ass_a_alpha[a]).sqrt()),
            det_a: mean(&det_a),
            ass_a: mean(&|a| ass_a_alpha[a]),
            det_re: mean(&det_re),
            det_pr: mean(&det_pr),
            ass_re: mean(&|a| ass_re_alpha[a]),
            ass_pr: mean(&|a| ass_pr_alpha[a]),
            loc_a: mean(&|a| loc_a_alpha[a]),
            tp,
            fn_,
            fp,
            ass_a_alpha,
            ass_re_alpha,
            ass_pr_alpha,
            loc_a_alpha,
        }
    }

    /// HOTA over several sequences (TrackEval's `COMBINED`): TP, FN and FP summed per α; AssA,
    /// AssRe, AssPr and LocA weighted by each sequence's TP at that α.
    pub fn combine(parts: &[Hota]) -> Self {
        let sum = |f: &dyn Fn(&Hota) -> [f64; ALPHAS]| -> [f64; ALPHAS] {
            std::array::from_fn(|a| parts.iter().map(|p| f(p)[a]).sum())
        };
        let tp = sum(&|p| p.tp);
        let weighted = |f: &dyn Fn(&Hota) -> [f64; ALPHAS]| -> [f64; ALPHAS] {
            std::array::from_fn(|a| {
                parts.iter().map(|p| f(p)[a] * p.tp[a]).sum::<f64>() / tp[a].max(1e-10)
            })
        };
        let loc: [f64; ALPHAS] = std::array::from_fn(|a| {
            parts
                .iter()
                .map(|p| p.loc_a_alpha[a] * p.tp[a])
                .sum::<f64>()
                .max(1e-10)
                / tp[a].max(1e-10)
        });
        let loc = if parts.is_empty() { [1.0; ALPHAS] } else { loc };
        Self::build(
            tp,
            sum(&|p| p.fn_),
            sum(&|p| p.fp),
            [
                weighted(&|p| p.ass_a_alpha),
                weighted(&|p| p.ass_re_alpha),
                weighted(&|p| p.ass_pr_alpha),
            ],
            loc,
        )
    }
}

/// The CLEAR MOT metrics at one IoU threshold.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Clear {
    /// Multi-object tracking accuracy, `(TP − FP − IDSW) / (TP + FN)`.
    pub mota: f64,
    /// Multi-object tracking precision: the mean IoU of the TPs.
    pub motp: f64,
    /// `(TP − FP) / (TP + FN)`.
    pub moda: f64,
    /// Matched ground-truth boxes.
    pub tp: u64,
    /// Unmatched ground-truth boxes.
    pub fn_: u64,
    /// Unmatched tracker boxes.
    pub fp: u64,
    /// Identity switches.
    pub id_switches: u64,
    /// Fragmentations (a ground-truth track's tracked stretches, minus one, summed).
    pub fragmentations: u64,
    /// Ground-truth tracks tracked for more than 80 % of their frames.
    pub mostly_tracked: u64,
    /// Those tracked for 20–80 %.
    pub partly_tracked: u64,
    /// Those tracked for less than 20 %.
    pub mostly_lost: u64,
    /// Σ IoU of the TPs (for combining MOTP).
    pub motp_sum: f64,
}

impl Clear {
    fn from_counts(c: Clear) -> Self {
        let gt = (c.tp + c.fn_) as f64;
        let (tp, fp, sw) = (c.tp as f64, c.fp as f64, c.id_switches as f64);
        Self {
            mota: (tp - fp - sw) / gt.max(1.0),
            moda: (tp - fp) / gt.max(1.0),
            motp: c.motp_sum / tp.max(1.0),
            ..c
        }
    }

    /// CLEAR over several sequences: the counts summed.
    pub fn combine(parts: &[Clear]) -> Self {
        let mut c = Clear::zero();
        for p in parts {
            c.tp += p.tp;
            c.fn_ += p.fn_;
            c.fp += p.fp;
            c.id_switches += p.id_switches;
            c.fragmentations += p.fragmentations;
            c.mostly_tracked += p.mostly_tracked;
            c.partly_tracked += p.partly_tracked;
            c.mostly_lost += p.mostly_lost;
            c.motp_sum += p.motp_sum;
        }
        Self::from_counts(c)
    }

    fn zero() -> Self {
        Self {
            mota: 0.0,
            motp: 0.0,
            moda: 0.0,
            tp: 0,
            fn_: 0,
            fp: 0,
            id_switches: 0,
            fragmentations: 0,
            mostly_tracked: 0,
            partly_tracked: 0,
            mostly_lost: 0,
            motp_sum: 0.0,
        }
    }
}

/// The identity metrics at one IoU threshold.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Identity {
    /// `IDTP / (IDTP + ½ IDFP + ½ IDFN)`.
    pub idf1: f64,
    /// Identity recall.
    pub idr: f64,
    /// Identity precision.
    pub idp: f64,
    /// Identity true positives.
    pub idtp: u64,
    /// Identity false negatives.
    pub idfn: u64,
    /// Identity false positives.
    pub idfp: u64,
}

impl Identity {
    fn from_counts(idtp: u64, idfn: u64, idfp: u64) -> Self {
        let (tp, fn_, fp) = (idtp as f64, idfn as f64, idfp as f64);
        Self {
            idf1: tp / (tp + 0.5 * fp + 0.5 * fn_).max(1.0),
            idr: tp / (tp + fn_).max(1.0),
            idp: tp / (tp + fp).max(1.0),
            idtp,
            idfn,
            idfp,
        }
    }

    /// Identity metrics over several sequences: the counts summed.
    pub fn combine(parts: &[Identity]) -> Self {
        Self::from_counts(
            parts.iter().map(|p| p.idtp).sum(),
            parts.iter().map(|p| p.idfn).sum(),
            parts.iter().map(|p| p.idfp).sum(),
        )
    }
}

/// All three families for one sequence (or combined).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MotMetrics {
    /// HOTA and its parts.
    pub hota: Hota,
    /// CLEAR MOT at IoU ≥ 0.5.
    pub clear: Clear,
    /// IDF1 and its parts at IoU ≥ 0.5.
    pub identity: Identity,
}

impl MotMetrics {
    /// Scores one sequence (CLEAR and Identity at IoU ≥ 0.5, as the MOT Challenge does).
    pub fn of(seq: &Sequence) -> Self {
        Self {
            hota: hota(seq),
            clear: clear(seq, 0.5),
            identity: identity(seq, 0.5),
        }
    }

    /// The metrics of several sequences together (TrackEval's `COMBINED` row).
    pub fn combine(parts: &[MotMetrics]) -> Self {
        let h: Vec<Hota> = parts.iter().map(|p| p.hota.clone()).collect();
        let c: Vec<Clear> = parts.iter().map(|p| p.clear).collect();
        let i: Vec<Identity> = parts.iter().map(|p| p.identity).collect();
        Self {
            hota: Hota::combine(&h),
            clear: Clear::combine(&c),
            identity: Identity::combine(&i),
        }
    }
}

/// Dense 0-based indices of the ids that occur in `frames`, sorted by id.
fn id_index(frames: &[Vec<(u64, BoxPx)>]) -> BTreeMap<u64, usize> {
    let mut ids: Vec<u64> = frames.iter().flatten().map(|(id, _)| *id).collect();
    ids.sort_unstable();
    ids.dedup();
    ids.into_iter().enumerate().map(|(k, id)| (id, k)).collect()
}

/// Per frame: ground-truth indices, tracker indices and the IoU matrix (row-major, gt × tr).
struct Prepared {
    gt: Vec<Vec<usize>>,
    tr: Vec<Vec<usize>>,
    iou: Vec<Vec<f64>>,
    n_gt: usize,
    n_tr: usize,
}

fn prepare(seq: &Sequence) -> Prepared {
    let gmap = id_index(&seq.gt);
    let tmap = id_index(&seq.tracker);
    let (mut gt, mut tr, mut iou) = (Vec::new(), Vec::new(), Vec::new());
    for t in 0..seq.frames() {
        let (g, k) = seq.frame(t);
        gt.push(g.iter().map(|(id, _)| gmap[id]).collect());
        tr.push(k.iter().map(|(id, _)| tmap[id]).collect());
        iou.push(
            g.iter()
                .flat_map(|(_, a)| k.iter().map(move |(_, b)| a.iou(b)))
                .collect(),
        );
    }
    Prepared {
        gt,
        tr,
        iou,
        n_gt: gmap.len(),
        n_tr: tmap.len(),
    }
}

/// The matching that maximises the sum of `score` (row-major `rows × cols`), every row or
/// column matched that can be (SciPy's `linear_sum_assignment(-score)`).
fn max_assign(score: &[f64], rows: usize, cols: usize) -> Vec<(usize, usize)> {
    let neg: Vec<f64> = score.iter().map(|s| -s).collect();
    assign(&neg, rows, cols, f64::INFINITY)
}

/// HOTA of one sequence (module docs).
pub fn hota(seq: &Sequence) -> Hota {
    let p = prepare(seq);
    let n_gt_dets: usize = p.gt.iter().map(Vec::len).sum();
    let n_tr_dets: usize = p.tr.iter().map(Vec::len).sum();
    let zero = [0.0; ALPHAS];
    if n_tr_dets == 0 || n_gt_dets == 0 {
        return Hota::build(
            zero,
            [n_gt_dets as f64; ALPHAS],
            [n_tr_dets as f64; ALPHAS],
            [zero; 3],
            [1.0; ALPHAS],
        );
    }
    let (ng, nt) = (p.n_gt, p.n_tr);
    // Global alignment score of every (gt id, tracker id) pair.
    let mut potential = vec![0.0f64; ng * nt];
    let mut gt_count = vec![0.0f64; ng];
    let mut tr_count = vec![0.0f64; nt];
    for t in 0..p.gt.len() {
        let (g, k, s) = (&p.gt[t], &p.tr[t], &p.iou[t]);
        for &i in g {
            gt_count[i] += 1.0;
        }
        for &j in k {
            tr_count[j] += 1.0;
        }
        if g.is_empty() || k.is_empty() {
            continue;
        }
        let m = k.len();
        let row: Vec<f64> = (0..g.len())
            .map(|r| s[r * m..(r + 1) * m].iter().sum())
            .collect();
        let col: Vec<f64> = (0..m)
            .map(|c| (0..g.len()).map(|r| s[r * m + c]).sum())
            .collect();
        for (r, &i) in g.iter().enumerate() {
            for (c, &j) in k.iter().enumerate() {
                let sim = s[r * m + c];
                let denom = col[c] + row[r] - sim;
                if denom > EPS {
                    potential[i * nt + j] += sim / denom;
                }
            }
        }
    }
    let global: Vec<f64> = (0..ng * nt)
        .map(|x| potential[x] / (gt_count[x / nt] + tr_count[x % nt] - potential[x]))
        .collect();
    let alpha = alphas();
    let (mut tp, mut fn_, mut fp, mut loc) = (zero, zero, zero, zero);
    let mut matches = vec![0.0f64; ALPHAS * ng * nt];
    for t in 0..p.gt.len() {
        let (g, k, s) = (&p.gt[t], &p.tr[t], &p.iou[t]);
        if g.is_empty() || k.is_empty() {
            for a in 0..ALPHAS {
                fp[a] += k.len() as f64;
                fn_[a] += g.len() as f64;
            }
            continue;
        }
        let m = k.len();
        let score: Vec<f64> = (0..g.len() * m)
            .map(|x| global[g[x / m] * nt + k[x % m]] * s[x])
            .collect();
        let pairs = max_assign(&score, g.len(), m);
        for a in 0..ALPHAS {
            let mut n = 0.0;
            for &(r, c) in &pairs {
                let sim = s[r * m + c];
                if sim >= alpha[a] - EPS {
                    n += 1.0;
                    loc[a] += sim;
                    matches[(a * ng + g[r]) * nt + k[c]] += 1.0;
                }
            }
            tp[a] += n;
            fn_[a] += g.len() as f64 - n;
            fp[a] += m as f64 - n;
        }
    }
    let mut ass = [zero; 3];
    for a in 0..ALPHAS {
        let (mut sa, mut sr, mut sp) = (0.0, 0.0, 0.0);
        for i in 0..ng {
            for j in 0..nt {
                let mc = matches[(a * ng + i) * nt + j];
                if mc == 0.0 {
                    continue;
                }
                sa += mc * mc / (gt_count[i] + tr_count[j] - mc).max(1.0);
                sr += mc * mc / gt_count[i].max(1.0);
                sp += mc * mc / tr_count[j].max(1.0);
            }
        }
        let d = tp[a].max(1.0);
        ass[0][a] = sa / d;
        ass[1][a] = sr / d;
        ass[2][a] = sp / d;
    }
    let loc_a: [f64; ALPHAS] = std::array::from_fn(|a| loc[a].max(1e-10) / tp[a].max(1e-10));
    Hota::build(tp, fn_, fp, ass, loc_a)
}

/// The CLEAR MOT metrics of one sequence at IoU ≥ `threshold` (module docs).
pub fn clear(seq: &Sequence, threshold: f64) -> Clear {
    let p = prepare(seq);
    let n_gt_dets: usize = p.gt.iter().map(Vec::len).sum();
    let n_tr_dets: usize = p.tr.iter().map(Vec::len).sum();
    let mut c = Clear::zero();
    if n_tr_dets == 0 || n_gt_dets == 0 {
        c.fn_ = n_gt_dets as u64;
        c.fp = n_tr_dets as u64;
        c.mostly_lost = if n_tr_dets == 0 { p.n_gt as u64 } else { 0 };
        // TrackEval reports MOTA 0 for these degenerate sequences.
        return c;
    }
    let ng = p.n_gt;
    let mut gt_count = vec![0u64; ng];
    let mut gt_matched = vec![0u64; ng];
    let mut gt_frag = vec![0u64; ng];
    let mut prev_id: Vec<Option<usize>> = vec![None; ng];
    let mut prev_step: Vec<Option<usize>> = vec![None; ng];
    for t in 0..p.gt.len() {
        let (g, k, s) = (&p.gt[t], &p.tr[t], &p.iou[t]);
        if g.is_empty() {
            c.fp += k.len() as u64;
            continue;
        }
        for &i in g {
            gt_count[i] += 1;
        }
        if k.is_empty() {
            c.fn_ += g.len() as u64;
            continue;
        }
        let m = k.len();
        let score: Vec<f64> = (0..g.len() * m)
            .map(|x| {
                let sim = s[x];
                if sim < threshold - EPS {
                    0.0
                } else {
                    let same = prev_step[g[x / m]] == Some(k[x % m]);
                    1000.0 * f64::from(u8::from(same)) + sim
                }
            })
            .collect();
        let pairs: Vec<(usize, usize)> = max_assign(&score, g.len(), m)
            .into_iter()
            .filter(|&(r, cc)| score[r * m + cc] > EPS)
            .collect();
        for &(r, cc) in &pairs {
            let (i, j) = (g[r], k[cc]);
            if prev_id[i].is_some_and(|pj| pj != j) {
                c.id_switches += 1;
            }
            gt_matched[i] += 1;
            c.motp_sum += s[r * m + cc];
        }
        let was_tracked: Vec<bool> = prev_step.iter().map(Option::is_some).collect();
        prev_step.iter_mut().for_each(|x| *x = None);
        for &(r, cc) in &pairs {
            prev_id[g[r]] = Some(k[cc]);
            prev_step[g[r]] = Some(k[cc]);
        }
        for i in 0..ng {
            if !was_tracked[i] && prev_step[i].is_some() {
                gt_frag[i] += 1;
            }
        }
        let n = pairs.len() as u64;
        c.tp += n;
        c.fn_ += g.len() as u64 - n;
        c.fp += m as u64 - n;
    }
    for i in 0..ng {
        if gt_count[i] == 0 {
            c.mostly_lost += 1;
            continue;
        }
        let ratio = gt_matched[i] as f64 / gt_count[i] as f64;
        if ratio > 0.8 {
            c.mostly_tracked += 1;
        } else if ratio >= 0.2 {
            c.partly_tracked += 1;
        } else {
            c.mostly_lost += 1;
        }
    }
    c.fragmentations = gt_frag.iter().filter(|&&f| f > 0).map(|f| f - 1).sum();
    Clear::from_counts(c)
}

/// The identity metrics of one sequence at IoU ≥ `threshold` (module docs).
pub fn identity(seq: &Sequence, threshold: f64) -> Identity {
    let p = prepare(seq);
    let n_gt_dets: usize = p.gt.iter().map(Vec::len).sum();
    let n_tr_dets: usize = p.tr.iter().map(Vec::len).sum();
    if n_tr_dets == 0 || n_gt_dets == 0 {
        return Identity {
            idf1: 0.0,
            idr: 0.0,
            idp: 0.0,
            idtp: 0,
            idfn: n_gt_dets as u64,
            idfp: n_tr_dets as u64,
        };
    }
    let (ng, nt) = (p.n_gt, p.n_tr);
    let mut potential = vec![0.0f64; ng * nt];
    let mut gt_count = vec![0.0f64; ng];
    let mut tr_count = vec![0.0f64; nt];
    for t in 0..p.gt.len() {
        let (g, k, s) = (&p.gt[t], &p.tr[t], &p.iou[t]);
        let m = k.len();
        for (r, &i) in g.iter().enumerate() {
            gt_count[i] += 1.0;
            for (cc, &j) in k.iter().enumerate() {
                if s[r * m + cc] >= threshold {
                    potential[i * nt + j] += 1.0;
                }
            }
        }
        for &j in k {
            tr_count[j] += 1.0;
        }
    }
    // The (ng + nt)² cost matrix: real ids against real ids, each with its own dummy partner.
    let size = ng + nt;
    let mut fn_mat = vec![0.0f64; size * size];
    let mut fp_mat = vec![0.0f64; size * size];
    for r in ng..size {
        for cc in 0..nt {
            fp_mat[r * size + cc] = 1e10;
        }
    }
    for r in 0..ng {
        for cc in nt..size {
            fn_mat[r * size + cc] = 1e10;
        }
    }
    for i in 0..ng {
        for j in 0..nt {
            fn_mat[i * size + j] = gt_count[i];
        }
        fn_mat[i * size + nt + i] = gt_count[i];
    }
    for j in 0..nt {
        for i in 0..ng {
            fp_mat[i * size + j] = tr_count[j];
        }
        fp_mat[(j + ng) * size + j] = tr_count[j];
    }
    for i in 0..ng {
        for j in 0..nt {
            fn_mat[i * size + j] -= potential[i * nt + j];
            fp_mat[i * size + j] -= potential[i * nt + j];
        }
    }
    let cost: Vec<f64> = fn_mat.iter().zip(&fp_mat).map(|(a, b)| a + b).collect();
    let pairs = assign(&cost, size, size, f64::INFINITY);
    let idfn: f64 = pairs.iter().map(|&(r, cc)| fn_mat[r * size + cc]).sum();
    let idfp: f64 = pairs.iter().map(|&(r, cc)| fp_mat[r * size + cc]).sum();
    let total: f64 = gt_count.iter().sum();
    let (idfn, idfp) = (idfn.round() as u64, idfp.round() as u64);
    Identity::from_counts(total as u64 - idfn, idfn, idfp)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn b(l: f64, t: f64, w: f64, h: f64) -> BoxPx {
        BoxPx::from_ltwh(l, t, w, h)
    }

    /// Two objects over `n` frames, far apart.
    fn two_objects(n: usize) -> Vec<Vec<(u64, BoxPx)>> {
        (0..n)
            .map(|k| {
                let x = 10.0 * k as f64;
                vec![(1, b(x, 0.0, 20.0, 20.0)), (2, b(x, 100.0, 20.0, 20.0))]
            })
            .collect()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn perfect_tracker_scores_one() {
        let gt = two_objects(10);
        // The tracker's ids differ from the ground truth's: only consistency matters.
        let tracker = gt
            .iter()
            .map(|f| f.iter().map(|(id, bb)| (id + 40, *bb)).collect())
            .collect();
        let m = MotMetrics::of(&Sequence { gt, tracker });
        assert!(close(m.hota.hota, 1.0), "{}", m.hota.hota);
        assert!(close(m.hota.det_a, 1.0) && close(m.hota.ass_a, 1.0));
        assert!(close(m.hota.loc_a, 1.0));
        assert!(close(m.identity.idf1, 1.0));
        assert!(close(m.clear.mota, 1.0));
        assert_eq!(m.clear.id_switches, 0);
        assert_eq!(m.clear.mostly_tracked, 2);
    }

    #[test]
    fn one_id_switch_worked_by_hand() {
        // One object over 4 frames, tracked exactly, as id 7 in frames 1–2 and id 8 in 3–4.
        let gt: Vec<Vec<(u64, BoxPx)>> =
            (0..4).map(|_| vec![(1, b(0.0, 0.0, 10.0, 10.0))]).collect();
        let tracker = (0..4)
            .map(|k| vec![(if k < 2 { 7 } else { 8 }, b(0.0, 0.0, 10.0, 10.0))])
            .collect();
        let m = MotMetrics::of(&Sequence { gt, tracker });
        // CLEAR: 4 TPs, one switch: MOTA = (4 − 0 − 1) / 4.
        assert_eq!(m.clear.id_switches, 1);
        assert!(close(m.clear.mota, 0.75));
        // Identity: gt 1 ↔ tracker 7 shares 2 frames; IDTP 2, IDFN 2 (frames 3–4), IDFP 2
        // (tracker 8's frames): IDF1 = 2 / (2 + 1 + 1) = 0.5.
        assert_eq!(
            (m.identity.idtp, m.identity.idfn, m.identity.idfp),
            (2, 2, 2)
        );
        assert!(close(m.identity.idf1, 0.5));
        // HOTA: every α has 4 TPs, no FN or FP: DetA = 1. Each TP's pair (gt 1, tracker 7 or
        // 8) has TPA 2, FNA 2, FPA 0: A = 2 / 4 = 0.5, so AssA = 0.5 and HOTA = √0.5.
        assert!(close(m.hota.det_a, 1.0));
        assert!(close(m.hota.ass_a, 0.5));
        assert!(close(m.hota.hota, 0.5f64.sqrt()));
    }

    #[test]
    fn missing_detection_worked_by_hand() {
        // Two frames of one object; the tracker misses frame 2 and reports a false box in it.
        let gt = vec![
            vec![(1, b(0.0, 0.0, 10.0, 10.0))],
            vec![(1, b(0.0, 0.0, 10.0, 10.0))],
        ];
        let tracker = vec![
            vec![(5, b(0.0, 0.0, 10.0, 10.0))],
            vec![(6, b(50.0, 50.0, 10.0, 10.0))],
        ];
        let m = MotMetrics::of(&Sequence { gt, tracker });
        // CLEAR: TP 1, FN 1, FP 1: MOTA = (1 − 1) / 2 = 0.
        assert_eq!((m.clear.tp, m.clear.fn_, m.clear.fp), (1, 1, 1));
        assert!(close(m.clear.mota, 0.0));
        assert_eq!(m.clear.id_switches, 0);
        assert_eq!(m.clear.partly_tracked, 1);
        // Identity: IDTP 1, IDFN 1, IDFP 1 (tracker 6): IDF1 = 1 / 2.
        assert!(close(m.identity.idf1, 0.5));
        // HOTA: TP 1, FN 1, FP 1 at every α: DetA = 1/3; the one TP's pair has TPA 1, FNA 1
        // (gt's other frame), FPA 0: A = 1/2. HOTA = √(1/6).
        assert!(close(m.hota.det_a, 1.0 / 3.0));
        assert!(close(m.hota.ass_a, 0.5));
        assert!(close(m.hota.hota, (1.0f64 / 6.0).sqrt()));
    }

    #[test]
    fn localisation_thresholds_count_a_half_overlap_for_the_low_alphas() {
        // One frame, IoU exactly 1/3 (10 × 10 boxes shifted by 5): a TP for α ≤ 1/3 only.
        let gt = vec![vec![(1, b(0.0, 0.0, 10.0, 10.0))]];
        let tracker = vec![vec![(1, b(5.0, 0.0, 10.0, 10.0))]];
        let h = hota(&Sequence { gt, tracker });
        let tps: Vec<f64> = h.tp.to_vec();
        // α = 0.05, 0.10, …, 0.30 (6 values) are ≤ 1/3.
        assert_eq!(tps.iter().filter(|&&t| t == 1.0).count(), 6);
        assert!(close(h.det_a, 6.0 / 19.0));
        assert!(close(h.loc_a, (6.0 / 3.0 + 13.0) / 19.0));
    }

    #[test]
    fn combining_sums_the_counts() {
        let gt = two_objects(5);
        let good = Sequence {
            gt: gt.clone(),
            tracker: gt.clone(),
        };
        let empty = Sequence {
            gt,
            tracker: vec![Vec::new(); 5],
        };
        let c = MotMetrics::combine(&[MotMetrics::of(&good), MotMetrics::of(&empty)]);
        // Half the ground truth found, all of it with the right identity.
        assert!(close(c.identity.idf1, 10.0 / (10.0 + 5.0)));
        assert!(close(c.clear.mota, 0.5));
        assert!(close(c.hota.det_a, 0.5));
        assert!(close(c.hota.ass_a, 1.0));
        assert!(close(c.hota.hota, 0.5f64.sqrt()));
    }

    #[test]
    fn rows_with_consider_flag_zero_are_not_ground_truth() {
        let row = |frame, id, conf| MotRow {
            frame,
            id,
            bbox: b(0.0, 0.0, 10.0, 10.0),
            confidence: conf,
        };
        let s = Sequence::from_rows(&[row(1, 1, 1.0), row(2, 1, 0.0)], &[row(1, 3, 0.9)], None);
        assert_eq!(s.frames(), 2);
        assert_eq!(s.gt[0].len(), 1);
        assert!(s.gt[1].is_empty());
        assert_eq!(s.tracker[0][0].0, 3);
    }
}
