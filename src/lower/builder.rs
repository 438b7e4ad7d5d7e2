//! Collects a stage's columns and rows in any order and lays them out in
//! Clarabel's cone order: equalities, then inequalities, then each
//! second-order or power cone block in the order it was made.
//!
//! The same calls also refill a problem lowered before ([`Builder::refill`]):
//! the sparsity pattern does not depend on the posture (docs/language.md
//! §7.5), so a sweep's later postures only write their numbers into the
//! first posture's `A`, `b`, `q` and `P`, and names are not made again.
//! A refill checks every column and row against the pattern it fills (its
//! span, its cone, the columns of its entries); anything else ends it, and
//! the caller lowers the stage afresh.

use super::{ColInfo, RowInfo, StageProblem};
use clarabel::algebra::CscMatrix;

/// One block of rows of the lowered problem and the cone its slacks lie in.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Cone {
    /// `s = 0`
    Zero(usize),
    /// `s >= 0`
    NonNeg(usize),
    /// `s0 >= |(s1, ..., sn)|`, a block of this many rows.
    SecondOrder(usize),
    /// `s0^a * s1^(1-a) >= |s2|`, three rows.
    Power(f64),
}

impl Cone {
    pub fn rows(&self) -> usize {
        match *self {
            Cone::Zero(n) | Cone::NonNeg(n) | Cone::SecondOrder(n) => n,
            Cone::Power(_) => 3,
        }
    }

    pub fn to_clarabel(self) -> clarabel::solver::SupportedConeT<f64> {
        use clarabel::solver::SupportedConeT::*;
        match self {
            Cone::Zero(n) => ZeroConeT(n),
            Cone::NonNeg(n) => NonnegativeConeT(n),
            Cone::SecondOrder(n) => SecondOrderConeT(n),
            Cone::Power(a) => PowerConeT(a),
        }
    }
}

/// One row of a cone block: what it is, its entries and its right side.
pub(crate) type ConeRow = (RowInfo, Vec<(usize, f64)>, f64);

struct Pending {
    info: RowInfo,
    entries: Vec<(usize, f64)>,
    rhs: f64,
    /// Where the row's name shows its value ([`Builder::name_with_value`]).
    value_at: Option<(usize, usize)>,
}

/// Where the numbers of a lowered problem go: for every row, in the
/// order its entries were given, their columns and their places in `A`'s
/// values; and the place of each column's diagonal in `P`.
#[derive(Clone, Debug, Default)]
pub(crate) struct Pattern {
    /// Row `r`'s entries are `row_start[r]..row_start[r + 1]`.
    row_start: Vec<usize>,
    entry_col: Vec<usize>,
    /// `usize::MAX` for an entry outside the columns (dropped).
    entry_pos: Vec<usize>,
    pdiag_pos: Vec<Option<usize>>,
    /// Per row: the bytes of its name that show its value, if it has one.
    value_at: Vec<Option<(usize, usize)>>,
}

/// A refill in progress: the problem being written and where each next
/// column and row goes.
struct Refill {
    p: StageProblem,
    pat: Pattern,
    next_col: usize,
    next_zero: usize,
    next_nonneg: usize,
    /// Index into `p.cones` of the next cone block, and its first row.
    next_block: usize,
    next_block_row: usize,
    /// False once anything differed from the pattern.
    ok: bool,
    /// The text of the next row's value where it changed.
    next_value: Option<String>,
}

impl Refill {
    fn row(&mut self, r: usize, info: RowInfo, entries: &[(usize, f64)], rhs: f64) {
        let (Some(&s), Some(&e)) = (self.pat.row_start.get(r), self.pat.row_start.get(r + 1))
        else {
            self.ok = false;
            return;
        };
        let (Some(cols), Some(pos)) = (self.pat.entry_col.get(s..e), self.pat.entry_pos.get(s..e))
        else {
            self.ok = false;
            return;
        };
        if cols.len() != entries.len() || cols.iter().zip(entries).any(|(c, (x, _))| c != x) {
            self.ok = false;
            return;
        }
        for (&k, &(_, v)) in pos.iter().zip(entries) {
            if let Some(x) = self.p.a.nzval.get_mut(k) {
                *x = v;
            }
        }
        let value = self.next_value.take();
        match (self.p.rows.get_mut(r), self.p.b.get_mut(r)) {
            (Some(old), Some(b)) if old.span == info.span => {
                // Only the rows whose name carries a number (a bound's
                // value) change their name: in place, where it shows it.
                if !info.name.is_empty() && info.name != old.name {
                    old.name = info.name;
                }
                if let (Some(text), Some(Some((s, e)))) = (value, self.pat.value_at.get_mut(r)) {
                    if old.name.get(*s..*e).is_some() {
                        old.name.replace_range(*s..*e, &text);
                        *e = *s + text.len();
                    } else {
                        self.ok = false;
                    }
                }
                old.kind = info.kind;
                *b = rhs;
            }
            _ => self.ok = false,
        }
    }
}

#[derive(Default)]
pub(crate) struct Builder {
    pub cols: Vec<ColInfo>,
    zero: Vec<Pending>,
    nonneg: Vec<Pending>,
    blocks: Vec<(Cone, Vec<Pending>)>,
    pub q: Vec<f64>,
    /// Diagonal entries of `P`.
    pub pdiag: Vec<(usize, f64)>,
    refill: Option<Box<Refill>>,
    /// Where the next row's name shows its value (a fresh lowering).
    next_value_at: Option<(usize, usize)>,
}

/// A finished problem: matrices in CSC form and rows in cone order.
pub(crate) struct Built {
    pub cols: Vec<ColInfo>,
    pub rows: Vec<RowInfo>,
    pub cones: Vec<Cone>,
    pub a: CscMatrix<f64>,
    pub b: Vec<f64>,
    pub p: CscMatrix<f64>,
    pub q: Vec<f64>,
    pub pattern: Pattern,
}

impl Builder {
    /// A builder that writes into `p`, lowered before with `pat`.
    pub fn refill(p: StageProblem, pat: Pattern) -> Builder {
        Builder {
            refill: Some(Box::new(Refill {
                p,
                pat,
                next_col: 0,
                next_zero: 0,
                next_nonneg: 0,
                next_block: 0,
                next_block_row: 0,
                ok: true,
                next_value: None,
            })),
            ..Builder::default()
        }
    }

    /// A name that does not depend on the posture: made when lowering
    /// afresh, left empty (no allocation) when refilling.
    pub fn name(&self, f: impl FnOnce() -> String) -> String {
        if self.refill.is_some() {
            String::new()
        } else {
            f()
        }
    }

    /// The name of the next `==` (`eq`) or `<=` row, which shows its
    /// value `text` between `head` and `tail` (made by `parts`). Lowering
    /// afresh, the name is made and where it shows the value kept; a
    /// refill makes no name: where the row's right side `rhs` changed,
    /// the old name's value is replaced by `text()` in place. A refill
    /// keeps the scales, so an unchanged right side is an unchanged value.
    pub fn name_with_value(
        &mut self,
        eq: bool,
        rhs: f64,
        text: impl FnOnce() -> String,
        parts: impl FnOnce() -> (String, String),
    ) -> String {
        let Some(r) = &mut self.refill else {
            let (head, tail) = parts();
            let text = text();
            self.next_value_at = Some((head.len(), head.len() + text.len()));
            return head + &text + &tail;
        };
        let (row, fits) = if eq {
            (r.next_zero, r.next_zero < r.p.n_zero)
        } else {
            (r.p.n_zero + r.next_nonneg, r.next_nonneg < r.p.n_nonneg)
        };
        r.next_value = match r.p.b.get(row) {
            Some(old) if fits && old.to_bits() == rhs.to_bits() => None,
            _ => Some(text()),
        };
        String::new()
    }

    pub fn col(&mut self, info: ColInfo) -> usize {
        if let Some(r) = &mut self.refill {
            let k = r.next_col;
            r.next_col += 1;
            if r.p.cols.get(k).is_none_or(|c| c.span != info.span) {
                r.ok = false;
            }
            if let Some(q) = r.p.q.get_mut(k) {
                *q = 0.0;
            }
            return k;
        }
        self.cols.push(info);
        self.q.push(0.0);
        self.cols.len() - 1
    }

    /// An equality row `entries · x = rhs`.
    pub fn eq(&mut self, info: RowInfo, entries: &[(usize, f64)], rhs: f64) {
        if let Some(r) = &mut self.refill {
            let k = r.next_zero;
            r.next_zero += 1;
            if k >= r.p.n_zero {
                r.ok = false;
                return;
            }
            r.row(k, info, entries, rhs);
            return;
        }
        let row = self.pending(info, entries, rhs);
        self.zero.push(row);
    }

    /// A fresh lowering's row, with where its name shows its value.
    fn pending(&mut self, info: RowInfo, entries: &[(usize, f64)], rhs: f64) -> Pending {
        Pending {
            info,
            entries: entries.to_vec(),
            rhs,
            value_at: self.next_value_at.take(),
        }
    }

    /// An inequality row `entries · x <= rhs`.
    pub fn le(&mut self, info: RowInfo, entries: &[(usize, f64)], rhs: f64) {
        if let Some(r) = &mut self.refill {
            let k = r.next_nonneg;
            r.next_nonneg += 1;
            if k >= r.p.n_nonneg {
                r.ok = false;
                return;
            }
            r.row(r.p.n_zero + k, info, entries, rhs);
            return;
        }
        let row = self.pending(info, entries, rhs);
        self.nonneg.push(row);
    }

    /// A cone block: row `i` has slack `rhs_i - entries_i · x`.
    pub fn cone(&mut self, cone: Cone, rows: Vec<ConeRow>) {
        if let Some(r) = &mut self.refill {
            // The blocks follow the zero and nonnegative cones.
            let first = usize::from(r.p.n_zero > 0) + usize::from(r.p.n_nonneg > 0);
            let k = first + r.next_block;
            r.next_block += 1;
            if r.p.cones.get(k) != Some(&cone) || cone.rows() != rows.len() {
                r.ok = false;
                return;
            }
            let start = r.p.n_zero + r.p.n_nonneg + r.next_block_row;
            r.next_block_row += rows.len();
            for (i, (info, entries, rhs)) in rows.into_iter().enumerate() {
                r.row(start + i, info, &entries, rhs);
            }
            return;
        }
        let rows = rows
            .into_iter()
            .map(|(info, entries, rhs)| Pending {
                info,
                entries,
                rhs,
                value_at: None,
            })
            .collect();
        self.blocks.push((cone, rows));
    }

    pub fn add_q(&mut self, c: usize, v: f64) {
        let q = match &mut self.refill {
            Some(r) => &mut r.p.q,
            None => &mut self.q,
        };
        if let Some(x) = q.get_mut(c) {
            *x += v;
        }
    }

    /// The refilled problem, or `None` if this posture's problem did not
    /// have the pattern it was filled into (or the builder was not a
    /// refill). `P`'s diagonal is summed in the order given, as
    /// [`Builder::finish`] sums it.
    pub fn finish_refill(self) -> Option<(StageProblem, Pattern)> {
        let mut r = *self.refill?;
        let blocks = r.p.cones.len() - usize::from(r.p.n_zero > 0) - usize::from(r.p.n_nonneg > 0);
        if !r.ok
            || r.next_col != r.p.cols.len()
            || r.next_zero != r.p.n_zero
            || r.next_nonneg != r.p.n_nonneg
            || r.next_block != blocks
        {
            return None;
        }
        let mut seen = vec![false; r.p.p.nzval.len()];
        for (c, v) in self.pdiag {
            let k = r.pat.pdiag_pos.get(c).copied().flatten()?;
            let (x, s) = (r.p.p.nzval.get_mut(k)?, seen.get_mut(k)?);
            if *s {
                *x += v;
            } else {
                *x = v;
                *s = true;
            }
        }
        if seen.iter().any(|s| !s) {
            return None;
        }
        Some((r.p, r.pat))
    }

    pub fn finish(self) -> Built {
        let n = self.cols.len();
        let mut cones = Vec::new();
        if !self.zero.is_empty() {
            cones.push(Cone::Zero(self.zero.len()));
        }
        if !self.nonneg.is_empty() {
            cones.push(Cone::NonNeg(self.nonneg.len()));
        }
        let mut all = self.zero;
        all.extend(self.nonneg);
        for (c, rows) in self.blocks {
            cones.push(c);
            all.extend(rows);
        }
        // Per column: (row, value, the entry's index in the order given).
        let mut cols: Vec<Vec<(usize, f64, usize)>> = vec![Vec::new(); n];
        let mut rows = Vec::with_capacity(all.len());
        let mut b = Vec::with_capacity(all.len());
        let mut pattern = Pattern::default();
        pattern.row_start.push(0);
        for (r, p) in all.into_iter().enumerate() {
            for (c, v) in p.entries {
                let id = pattern.entry_col.len();
                pattern.entry_col.push(c);
                pattern.entry_pos.push(usize::MAX);
                if let Some(col) = cols.get_mut(c) {
                    col.push((r, v, id));
                }
            }
            pattern.row_start.push(pattern.entry_col.len());
            pattern.value_at.push(p.value_at);
            rows.push(p.info);
            b.push(p.rhs);
        }
        let m = rows.len();
        let mut pcols: Vec<Vec<(usize, f64, usize)>> = vec![Vec::new(); n];
        for (c, v) in self.pdiag {
            if let Some(col) = pcols.get_mut(c) {
                match col.first_mut() {
                    Some(x) => x.1 += v,
                    None => col.push((c, v, 0)),
                }
            }
        }
        let p = csc(n, pcols, &mut []);
        pattern.pdiag_pos = (0..n)
            .map(|c| {
                let (s, e) = (p.colptr.get(c).copied()?, p.colptr.get(c + 1).copied()?);
                (e > s).then_some(s)
            })
            .collect();
        Built {
            cols: self.cols,
            rows,
            cones,
            a: csc(m, cols, &mut pattern.entry_pos),
            b,
            p,
            q: self.q,
            pattern,
        }
    }
}

/// A CSC matrix of `m` rows from its columns' entries, each column sorted
/// by row (entries of one row keep their order); `pos[id]` becomes the
/// place of entry `id` in the values.
fn csc(m: usize, cols: Vec<Vec<(usize, f64, usize)>>, pos: &mut [usize]) -> CscMatrix<f64> {
    let n = cols.len();
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for mut c in cols {
        c.sort_by_key(|x| x.0);
        for (r, v, id) in c {
            if let Some(p) = pos.get_mut(id) {
                *p = nzval.len();
            }
            rowval.push(r);
            nzval.push(v);
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}
