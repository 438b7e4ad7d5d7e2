//! Snapshots of compiled problems for model authors (`pelv test
//! --snapshots`, `pelv diff`): each stage lowered at a posture, with its
//! solution, as lines `KEY = VALUE` keyed by the names of rows and
//! columns, and a diff of two such texts by name ("row `beam.Mz`, column
//! `m1`: 0.5 -> 0.52", "column `psoas_r` added").
//!
//! Numbers are printed at a stated precision so that a snapshot is the
//! same on every machine and thread count: coefficients, `q` and `b` as
//! lowered (scaled) to 6 significant digits with |x| < 1e-12 as 0; the
//! solution to 5 significant digits, values below 1e-6 of the largest of
//! their kind as 0.

use crate::diagnostic::Diagnostic;
use crate::eval::env_for;
use crate::lower::{lower_stage, posture, Layout, StageProblem};
use crate::model::*;
use crate::solve::{solve_posture, Solution, Solvers};
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write;

/// One stage's snapshot: its name and its lines in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    pub stage: String,
    pub lines: Vec<(String, String)>,
}

/// `x` rounded to `digits` significant digits, printed shortest.
pub fn round_sig(x: f64, digits: usize, zero_below: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x.abs() <= zero_below || x == 0.0 {
        return "0".into();
    }
    let r: f64 = format!("{x:.*e}", digits.saturating_sub(1))
        .parse()
        .unwrap_or(x);
    format!("{r}")
}

/// Every stage at the posture `over`, solved in order (later stages see
/// the optima before them, as in `pelv compile`).
pub fn snapshots(
    model: &Model,
    lay: &Layout,
    over: &[(ParamId, f64)],
    max_iter: Option<u32>,
) -> Result<Vec<Snapshot>, Vec<Diagnostic>> {
    let mut diags = Vec::new();
    let env = env_for(model, over, &mut diags);
    let mut solvers = Solvers::single(max_iter);
    let sol =
        solve_posture(model, lay, env.clone(), &[], &mut solvers, false).map_err(|f| f.diags)?;
    let (mut nums, scaled) = posture(model, lay, env, &mut diags);
    let lay = scaled.as_ref().unwrap_or(lay);
    for ((i, st), stage) in sol.stages.iter().enumerate().zip(model.stages.values()) {
        if let Some(v) = nums.env.stages.get_mut(i) {
            *v = st.objective * stage.objective.report_unit().1;
        }
    }
    let last = model.stages.len().saturating_sub(1);
    let mut out = Vec::new();
    for (i, s) in model.stages.ids().enumerate() {
        let p = lower_stage(model, lay, &nums, s, &[], &mut diags);
        let mut lines = problem_lines(&p);
        if let Some(o) = sol.stages.get(i) {
            lines.push((
                "objective".into(),
                format!("{} {}", round_sig(o.objective, 5, 0.0), o.unit),
            ));
        }
        if i == last {
            lines.extend(solution_lines(model, &sol));
        }
        out.push(Snapshot {
            stage: model.stages[s].name.clone(),
            lines,
        });
    }
    if diags.iter().any(Diagnostic::is_error) {
        return Err(diags);
    }
    Ok(out)
}

/// Names made unique by `#2`, `#3` for repeats.
fn unique(names: impl Iterator<Item = String>) -> Vec<String> {
    let mut seen: HashMap<String, usize> = HashMap::new();
    names
        .map(|n| {
            let k = seen.entry(n.clone()).or_insert(0);
            *k += 1;
            if *k == 1 {
                n
            } else {
                format!("{n} #{k}")
            }
        })
        .collect()
}

fn problem_lines(p: &StageProblem) -> Vec<(String, String)> {
    let num = |x: f64| round_sig(x, 6, 1e-12);
    let cols = unique(p.cols.iter().map(|c| c.name.clone()));
    let rows = unique(p.rows.iter().map(|r| r.name.clone()));
    let mut lines = Vec::new();
    for (i, c) in cols.iter().enumerate() {
        lines.push((
            format!("column `{c}` q"),
            num(p.q.get(i).copied().unwrap_or(0.0)),
        ));
    }
    let mut entries: BTreeMap<(usize, usize), f64> = BTreeMap::new();
    for c in 0..p.a.n {
        let a = p.a.colptr.get(c).copied().unwrap_or(0);
        let b = p.a.colptr.get(c + 1).copied().unwrap_or(a);
        for k in a..b {
            if let (Some(r), Some(v)) = (p.a.rowval.get(k), p.a.nzval.get(k)) {
                entries.insert((*r, c), *v);
            }
        }
    }
    for (i, r) in rows.iter().enumerate() {
        let cone = if i < p.n_zero { "zero" } else { "nonnegative" };
        lines.push((
            format!("row `{r}` b"),
            format!("{} ({cone} cone)", num(p.b.get(i).copied().unwrap_or(0.0))),
        ));
        for ((_, c), v) in entries.range((i, 0)..(i + 1, 0)) {
            if let Some(cn) = cols.get(*c) {
                lines.push((format!("row `{r}`, column `{cn}`"), num(*v)));
            }
        }
    }
    for c in 0..p.p.n {
        let a = p.p.colptr.get(c).copied().unwrap_or(0);
        let b = p.p.colptr.get(c + 1).copied().unwrap_or(a);
        for k in a..b {
            if let (Some(r), Some(v)) = (p.p.rowval.get(k), p.p.nzval.get(k)) {
                if let (Some(rn), Some(cn)) = (cols.get(*r), cols.get(c)) {
                    lines.push((format!("P column `{rn}`, column `{cn}`"), num(*v)));
                }
            }
        }
    }
    lines
}

fn solution_lines(model: &Model, sol: &Solution) -> Vec<(String, String)> {
    let fmax = sol.forces.iter().fold(0.0f64, |m, f| m.max(f.abs()));
    let smax = sol
        .stresses
        .iter()
        .flatten()
        .fold(0.0f64, |m, f| m.max(f.abs()));
    let jmax = sol
        .joints
        .iter()
        .flatten()
        .fold(0.0f64, |m, f| m.max(f.abs()));
    let mut lines = Vec::new();
    for (e, el) in model.elements.iter() {
        lines.push((
            format!("force `{}`", el.name),
            format!("{} N", round_sig(sol.force(e), 5, 1e-6 * fmax)),
        ));
        if let Some(s) = sol.stress(e) {
            lines.push((
                format!("stress `{}`", el.name),
                format!("{} MPa", round_sig(s, 5, 1e-6 * smax)),
            ));
        }
    }
    for (j, jt) in model.joints.iter() {
        let r = sol.joints.get(j.idx()).copied().unwrap_or([0.0; 3]);
        for (k, c) in ["x", "y", "z"].iter().enumerate() {
            let v = r.get(k).copied().unwrap_or(0.0);
            lines.push((
                format!("joint `{}`.{c}", jt.name),
                format!("{} N", round_sig(v, 5, 1e-6 * jmax)),
            ));
        }
    }
    lines
}

/// The text of a snapshot file.
pub fn render(file: &str, s: &Snapshot) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# pelv snapshot of {file}, stage `{}`, at the default posture",
        s.stage
    );
    let _ = writeln!(
        t,
        "# coefficients as lowered (scaled) to 6 significant digits; solution to 5"
    );
    for (k, v) in &s.lines {
        let _ = writeln!(t, "{k} = {v}");
    }
    t
}

/// The lines of a snapshot file (comments and blank lines skipped).
pub fn parse(text: &str) -> Vec<(String, String)> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .filter_map(|l| {
            // A name may hold ` = ` (a couple's row): split after the key's
            // last backquoted name.
            let from = l.rfind('`').map_or(0, |i| i + 1);
            let at = from + l.get(from..)?.find(" = ")?;
            Some((l.get(..at)?.to_string(), l.get(at + 3..)?.to_string()))
        })
        .collect()
}

/// The owner of a key: the column or row an entry belongs to, so that
/// an added column is one line, not one per entry.
fn owners(key: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = key;
    while let Some(i) = rest.find('`') {
        let before = rest.get(..i).unwrap_or("");
        let word = before
            .trim_end()
            .trim_end_matches(',')
            .rsplit(' ')
            .next()
            .unwrap_or("");
        let after = rest.get(i + 1..).unwrap_or("");
        let Some(j) = after.find('`') else { break };
        let name = after.get(..j).unwrap_or("");
        out.push(format!("{} `{name}`", word.trim()));
        rest = after.get(j + 1..).unwrap_or("");
    }
    out
}

/// The differences between two snapshots, by name, in the new order
/// (removed keys after): changed values, then added and removed rows and
/// columns as one line each.
pub fn diff(old: &[(String, String)], new: &[(String, String)]) -> Vec<String> {
    let o: HashMap<&str, &str> = old.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
    let n: HashMap<&str, &str> = new.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
    // Owners (rows, columns, elements) present only on one side.
    let owners_of = |lines: &[(String, String)]| -> Vec<String> {
        let mut v: Vec<String> = Vec::new();
        for (k, _) in lines {
            for w in owners(k) {
                if !v.contains(&w) {
                    v.push(w);
                }
            }
        }
        v
    };
    let (oo, no) = (owners_of(old), owners_of(new));
    let added: Vec<&String> = no.iter().filter(|w| !oo.contains(w)).collect();
    let removed: Vec<&String> = oo.iter().filter(|w| !no.contains(w)).collect();
    let gone = |k: &str, set: &[&String]| owners(k).iter().any(|w| set.contains(&w));
    let mut out = Vec::new();
    for (k, v) in new {
        match o.get(k.as_str()) {
            Some(ov) if ov != v => out.push(format!("{k}: {ov} -> {v}")),
            Some(_) => {}
            None if gone(k, &added) => {}
            None => out.push(format!("{k} added: {v}")),
        }
    }
    for w in &added {
        out.push(format!("{w} added"));
    }
    for (k, v) in old {
        if !n.contains_key(k.as_str()) && !gone(k, &removed) {
            out.push(format!("{k} removed (was {v})"));
        }
    }
    for w in &removed {
        out.push(format!("{w} removed"));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn l(k: &str, v: &str) -> (String, String) {
        (k.to_string(), v.to_string())
    }

    #[test]
    fn rounds_to_a_stated_precision() {
        assert_eq!(round_sig(0.520000000001, 6, 0.0), "0.52");
        assert_eq!(round_sig(123456.7, 6, 0.0), "123457");
        assert_eq!(round_sig(3e-13, 6, 1e-12), "0");
        assert_eq!(round_sig(-0.0, 6, 0.0), "0");
    }

    #[test]
    fn diffs_by_name() {
        let old = vec![
            l("column `m1` q", "0"),
            l("row `beam.Mz` b", "1 (zero cone)"),
            l("row `beam.Mz`, column `m1`", "0.5"),
        ];
        let new = vec![
            l("column `m1` q", "0"),
            l("column `psoas_r` q", "0"),
            l("row `beam.Mz` b", "1 (zero cone)"),
            l("row `beam.Mz`, column `m1`", "0.52"),
            l("row `beam.Mz`, column `psoas_r`", "0.1"),
        ];
        assert_eq!(
            diff(&old, &new),
            vec![
                "row `beam.Mz`, column `m1`: 0.5 -> 0.52".to_string(),
                "column `psoas_r` added".to_string(),
            ]
        );
        assert_eq!(
            diff(&new, &old),
            vec![
                "row `beam.Mz`, column `m1`: 0.52 -> 0.5".to_string(),
                "column `psoas_r` removed".to_string(),
            ]
        );
        assert!(diff(&old, &old).is_empty());
        let couple = vec![l("row `couple a = 1 * b`, column `a`", "3")];
        let text = render(
            "a.pelv",
            &Snapshot {
                stage: "s".into(),
                lines: couple.clone(),
            },
        );
        assert_eq!(parse(&text), couple);
        let text = render(
            "a.pelv",
            &Snapshot {
                stage: "s".into(),
                lines: new.clone(),
            },
        );
        assert_eq!(parse(&text), new);
    }
}
