//! Reports: solutions as tables, JSON and CSV; lowered stages as the
//! snapshot text, JSON, MPS and Clarabel's own JSON problem format.

use crate::diagnostic::Diagnostic;
use crate::lower::{fmt_num, Cone, Layout, ProblemKind, StageProblem};
use crate::model::*;
use crate::solve::Solution;
use crate::syntax::ast::ElementKind;
use serde::Serialize;
use serde_json::{json, Value};
use std::fmt::Write;

fn kind_word(k: ElementKind) -> &'static str {
    k.word()
}

/// The `pelv solve --format json` object (fields fixed by the CLI contract).
pub fn solution_json(model: &Model, sol: &Solution) -> Value {
    let params: serde_json::Map<String, Value> = model
        .params
        .iter()
        .map(|(p, par)| {
            (
                par.name.clone(),
                json!(round15(
                    sol.params.get(p.idx()).copied().unwrap_or(f64::NAN)
                )),
            )
        })
        .collect();
    let stages: Vec<Value> = sol
        .stages
        .iter()
        .map(|s| {
            json!({
                "name": s.name, "kind": s.kind, "status": s.status,
                "objective": round15(s.objective), "objective_unit": s.unit,
                "iterations": s.iterations, "solve_time_s": s.solve_time_s,
                "certified": s.certified, "binding": s.binding,
            })
        })
        .collect();
    let forces: Vec<Value> = model
        .elements
        .iter()
        .filter(|(_, el)| !el.is_actuator())
        .map(|(e, el)| {
            json!({
                "name": el.name, "kind": kind_word(el.kind),
                "force_n": round15(sol.force(e)),
                "stress_mpa": sol.stress(e).map(round15),
            })
        })
        .collect();
    let joints: Vec<Value> = model
        .joints
        .iter()
        .map(|(j, jt)| {
            let r = sol.joints.get(j.idx()).copied().unwrap_or([0.0; 3]);
            let mut o = json!({
                "name": jt.name, "x_n": round15(r[0]), "y_n": round15(r[1]), "z_n": round15(r[2]),
                "axes": model.links[jt.axes].name,
            });
            if let (Some(m), Some(obj)) = (sol.moment(j), o.as_object_mut()) {
                obj.insert("mx_nm".into(), json!(round15(m[0])));
                obj.insert("my_nm".into(), json!(round15(m[1])));
                obj.insert("mz_nm".into(), json!(round15(m[2])));
            }
            if let (Some(m), Some(obj)) = (sol.net_moment(j), o.as_object_mut()) {
                obj.insert("net_mx_nm".into(), json!(round15(m[0])));
                obj.insert("net_my_nm".into(), json!(round15(m[1])));
                obj.insert("net_mz_nm".into(), json!(round15(m[2])));
            }
            o
        })
        .collect();
    let mut out = json!({
        "model": model.name,
        "params": params,
        "stages": stages,
        "forces": forces,
        "joints": joints,
        "equilibrium_residual_n": sol.residual,
    });
    let actuators: Vec<Value> = model
        .elements
        .iter()
        .filter(|(_, el)| el.is_actuator())
        .map(|(e, el)| {
            json!({
                "name": el.name,
                "coordinate": actuator_coord(model, el),
                "value": round15(sol.force(e)),
                "unit": actuator_unit(model, el),
                "control": sol.activation(e).map(round15),
            })
        })
        .collect();
    if let (false, Some(o)) = (actuators.is_empty(), out.as_object_mut()) {
        o.insert("actuators".into(), Value::Array(actuators));
    }
    out
}

/// The param an actuator drives, by name.
fn actuator_coord<'a>(model: &'a Model, el: &Element) -> &'a str {
    el.coord.map_or("", |(p, _)| model.params[p].name.as_str())
}

/// An actuator's generalised force's unit: N*m on an angle, N on a length.
pub fn actuator_unit(model: &Model, el: &Element) -> &'static str {
    match el.coord {
        Some((p, _)) if model.params[p].dim == crate::units::Dim::ANGLE => "N*m",
        _ => "N",
    }
}

pub fn solution_table(model: &Model, sol: &Solution) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model {}", model.name);
    for st in &sol.stages {
        let _ = writeln!(
            s,
            "stage {:<16} {:?} {:<14} objective {:>12} {:<5} ({} iterations{}, {:.2} ms)",
            st.name,
            st.kind,
            st.status,
            fmt_objective(st.objective),
            st.unit,
            st.iterations,
            if st.certified { ", certified" } else { "" },
            st.solve_time_s * 1e3
        );
    }
    let _ = writeln!(
        s,
        "\n{:<36} {:<9} {:>12} {:>12}",
        "element", "kind", "force N", "stress MPa"
    );
    for (e, el) in model.elements.iter().filter(|(_, el)| !el.is_actuator()) {
        let f = sol.force(e);
        let st = sol.stress(e).map_or("-".to_string(), fmt_sig);
        let _ = writeln!(
            s,
            "{:<36} {:<9} {:>12} {:>12}",
            el.name,
            kind_word(el.kind),
            fmt_sig(f),
            st
        );
    }
    if model.elements.values().any(Element::is_actuator) {
        let _ = writeln!(
            s,
            "\n{:<36} {:<20} {:>12} {:<4} {:>12}",
            "actuator", "coordinate", "value", "unit", "control"
        );
        for (e, el) in model.elements.iter().filter(|(_, el)| el.is_actuator()) {
            let _ = writeln!(
                s,
                "{:<36} {:<20} {:>12} {:<4} {:>12}",
                el.name,
                actuator_coord(model, el),
                fmt_sig(sol.force(e)),
                actuator_unit(model, el),
                sol.activation(e).map_or("-".to_string(), fmt_sig)
            );
        }
    }
    if !model.joints.is_empty() {
        let _ = writeln!(
            s,
            "\n{:<20} {:>12} {:>12} {:>12}  axes",
            "joint", "x N", "y N", "z N"
        );
        let moments = model.joints.iter().any(|(j, _)| sol.moment(j).is_some());
        for (j, jt) in model.joints.iter() {
            let r = sol.joints.get(j.idx()).copied().unwrap_or([0.0; 3]);
            joint_line(&mut s, &jt.name, r, &model.links[jt.axes].name);
        }
        if moments {
            let _ = writeln!(
                s,
                "\n{:<20} {:>12} {:>12} {:>12}  axes",
                "joint moment", "mx N*m", "my N*m", "mz N*m"
            );
            for (j, jt) in model.joints.iter() {
                if let Some(m) = sol.moment(j) {
                    joint_line(&mut s, &jt.name, m, &model.links[jt.axes].name);
                }
            }
        }
        if model
            .joints
            .iter()
            .any(|(j, _)| sol.net_moment(j).is_some())
        {
            let _ = writeln!(
                s,
                "\n{:<20} {:>12} {:>12} {:>12}  axes",
                "net joint moment", "mx N*m", "my N*m", "mz N*m"
            );
            for (j, jt) in model.joints.iter() {
                if let Some(m) = sol.net_moment(j) {
                    joint_line(&mut s, &jt.name, m, &model.links[jt.axes].name);
                }
            }
        }
    }
    let _ = writeln!(s, "\nequilibrium residual {:.2e} (N, N*m)", sol.residual);
    s
}

/// One line of the joint tables: three components and the axes link.
fn joint_line(s: &mut String, name: &str, v: [f64; 3], axes: &str) {
    let _ = writeln!(
        s,
        "{:<20} {:>12} {:>12} {:>12}  {}",
        name,
        fmt_sig(v[0]),
        fmt_sig(v[1]),
        fmt_sig(v[2]),
        axes
    );
}

/// `pelv solve --explain`: what limits the last stage, in words, and the
/// change of its objective per unit of each load.
pub fn explain(model: &Model, sol: &Solution) -> String {
    let mut s = String::new();
    let Some(last) = sol.stages.last() else {
        return s;
    };
    let unit = &last.unit;
    let _ = writeln!(
        s,
        "stage `{}` ({} {unit}) is decided by:",
        last.name,
        fmt_objective(last.objective)
    );
    if last.binding.is_empty() {
        let _ = writeln!(
            s,
            "  no bound, couple or stage constraint: only equilibrium and tension"
        );
    }
    for b in &last.binding {
        let _ = writeln!(
            s,
            "  {}: {} {} per unit of its right side",
            binding_words(model, b),
            fmt_sig(b.multiplier),
            b.unit
        );
    }
    let loads: Vec<(String, f64, String)> = model
        .loads
        .values()
        .zip(&sol.load_sensitivity)
        .filter_map(|(l, v)| v.as_ref().map(|(x, u)| (l.name.clone(), *x, u.clone())))
        .collect();
    if !loads.is_empty() {
        let _ = writeln!(s, "change of the objective per unit of each load (along its own direction, earlier stages held):");
        for (n, v, u) in loads {
            let _ = writeln!(s, "  load `{n}`: {} {unit} per {u}", fmt_sig(v));
        }
    }
    s
}

/// One binding constraint in the model's words.
fn binding_words(model: &Model, b: &crate::solve::Binding) -> String {
    use crate::lower::RowKind;
    let target_name = |t: Target| match t {
        Target::Force(e) | Target::Stress(e) | Target::Activation(e) => {
            format!("`{}`", model.elements[e].name)
        }
        Target::JointComp(j, _)
        | Target::JointMoment(j, _)
        | Target::Norm(j)
        | Target::Friction(j) => {
            format!("joint `{}`", model.joints[j].name)
        }
    };
    let value = b
        .constraint
        .split_once(" <= ")
        .or_else(|| b.constraint.split_once(" >= "))
        .or_else(|| b.constraint.split_once(" == "))
        .map(|x| x.1.to_string())
        .unwrap_or_default();
    match b.kind {
        Some(RowKind::StageBound(t)) => format!("{} at the stage bound {value}", target_name(t)),
        Some(RowKind::Bound(t)) => {
            format!("{} at its bound {value} ({})", target_name(t), b.constraint)
        }
        Some(RowKind::ConeBound {
            target: t @ Target::Friction(_),
            ..
        }) => {
            format!(
                "{} at its friction limit ({})",
                target_name(t),
                b.constraint
            )
        }
        Some(RowKind::ConeBound { target: t, .. }) => {
            format!("{} at its bound ({})", target_name(t), b.constraint)
        }
        Some(RowKind::Couple) => {
            format!("the couple {}", b.constraint.trim_start_matches("couple "))
        }
        Some(RowKind::Hinge(j)) => format!(
            "hinge `{}` (no moment about its axis)",
            model.joints[j].name
        ),
        Some(RowKind::Twist { joint, .. }) => format!(
            "joint `{}` (no work on its motion: {})",
            model.joints[joint].name, b.constraint
        ),
        _ => b.constraint.clone(),
    }
}

/// Rounds tiny solver noise to zero and prints six significant digits.
/// A stage's objective, to 6 significant digits. Unlike [`fmt_sig`],
/// which reads forces below 1e-7 as the solver's zero, an objective is
/// shown down to 1e-12: a sum of squared stresses of a light load is
/// legitimately 1e-8 MPa² (it was printed as 0).
pub fn fmt_objective(x: f64) -> String {
    if x.abs() < 1e-12 {
        return "0".into();
    }
    if x.abs() < 1e-7 {
        return format!("{x:.5e}");
    }
    fmt_sig(x)
}

pub fn fmt_sig(x: f64) -> String {
    if x.abs() < 1e-7 {
        return "0".into();
    }
    if x.abs() < 1e-3 || x.abs() >= 1e7 {
        return format!("{x:.5e}");
    }
    let r: f64 = format!("{x:.5e}").parse().unwrap_or(x);
    format!("{r}")
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

pub fn solution_csv(model: &Model, sol: &Solution) -> String {
    let net = model
        .joints
        .iter()
        .any(|(j, _)| sol.net_moment(j).is_some());
    // Net moments need the moment columns before them, empty for a ball.
    let moments = net || model.joints.iter().any(|(j, _)| sol.moment(j).is_some());
    let mut s = String::from("name,kind,force_n,stress_mpa,x_n,y_n,z_n");
    if moments {
        s.push_str(",mx_nm,my_nm,mz_nm");
    }
    if net {
        s.push_str(",net_mx_nm,net_my_nm,net_mz_nm");
    }
    // Actuators' generalised forces are N*m or N, not a tension: their own
    // columns, only in a model that has actuators.
    let acts = model.elements.values().any(Element::is_actuator);
    if acts {
        s.push_str(",value,unit,control");
    }
    s.push('\n');
    let none = if acts { ",,," } else { "" };
    let three = |v: Option<[f64; 3]>| match v {
        Some(m) => format!(",{},{},{}", fmt_csv(m[0]), fmt_csv(m[1]), fmt_csv(m[2])),
        None => ",,,".to_string(),
    };
    let tail = ",,,".repeat(usize::from(moments) + usize::from(net));
    for (e, el) in model.elements.iter() {
        let f = sol.force(e);
        if el.is_actuator() {
            let c = sol.activation(e).map_or(String::new(), fmt_csv);
            let _ = writeln!(
                s,
                "{},actuator,,,,,{tail},{},{},{c}",
                csv_field(&el.name),
                fmt_csv(f),
                actuator_unit(model, el)
            );
            continue;
        }
        let st = sol.stress(e).map_or(String::new(), fmt_csv);
        let _ = writeln!(
            s,
            "{},{},{},{},,,{tail}{none}",
            csv_field(&el.name),
            kind_word(el.kind),
            fmt_csv(f),
            st
        );
    }
    for (j, jt) in model.joints.iter() {
        let r = sol.joints.get(j.idx()).copied().unwrap_or([0.0; 3]);
        let mut m = String::new();
        if moments {
            m.push_str(&three(sol.moment(j)));
        }
        if net {
            m.push_str(&three(sol.net_moment(j)));
        }
        let _ = writeln!(
            s,
            "{},joint,,,{},{},{}{m}{none}",
            csv_field(&jt.name),
            fmt_csv(r[0]),
            fmt_csv(r[1]),
            fmt_csv(r[2])
        );
    }
    s
}

/// A number as CSV and JSON write it: rounded to 15 significant digits
/// (far finer than the solver's tolerances), then the shortest text that
/// reads back to that rounded value, so a sweep value computed as
/// `0.05 * 3` prints `0.15`, not `0.15000000000000002`. `-0` prints `0`;
/// magnitudes below 1e-6 or from 1e15 up take an exponent (`1.5e-13`).
pub fn fmt_csv(x: f64) -> String {
    let mut s = String::new();
    push_csv_num(&mut s, x);
    s
}

/// [`fmt_csv`] by the longer way it is defined: round, read back, print
/// the shortest text (what [`push_csv_num`] must give, digit for digit).
fn fmt_csv_by_parsing(x: f64) -> String {
    let r = round15(x);
    // Tiny residuals read better with an exponent than as a row of zeros.
    if r != 0.0 && r.is_finite() && (r.abs() < 1e-6 || r.abs() >= 1e15) {
        return format!("{r:e}");
    }
    r.to_string()
}

/// Appends [`fmt_csv`]`(x)` to `out` without reading the rounded value
/// back: the 15 digits of `{:.14e}` less their trailing zeros are already
/// the shortest text of the rounded value (two numbers of 15 significant
/// digits are farther apart than a double's spacing, so no shorter text
/// reads back to it), and only need placing around the decimal point.
/// Far from 1 (where rounding may overflow or meet subnormals) it takes
/// the long way.
pub fn push_csv_num(out: &mut String, x: f64) {
    use std::fmt::Write;
    let a = x.abs();
    if x == 0.0 {
        // Both zeros round to 0 and print as "0".
        out.push('0');
        return;
    }
    if !x.is_finite() || !(1e-300..=1e300).contains(&a) {
        out.push_str(&fmt_csv_by_parsing(x));
        return;
    }
    let Some((digits, exp)) = digits15(a) else {
        out.push_str(&fmt_csv_by_parsing(x));
        return;
    };
    let mut nd = digits.len();
    while nd > 1 && digits.get(nd - 1) == Some(&b'0') {
        nd -= 1;
    }
    let digits = digits.get(..nd).unwrap_or(&[]);
    if x < 0.0 {
        out.push('-');
    }
    let push = |out: &mut String, d: &[u8]| {
        for &c in d {
            out.push(char::from(c));
        }
    };
    // The exponent is the rounded value's (9.999...95 rounds to 1e1), as
    // the long way decides on the rounded value: below 1e-6 or from 1e15.
    if !(-6..15).contains(&exp) {
        // `{:e}`: `d.ddde<exp>`.
        push(out, digits.get(..1).unwrap_or(&[]));
        if nd > 1 {
            out.push('.');
            push(out, digits.get(1..).unwrap_or(&[]));
        }
        out.push('e');
        let _ = write!(out, "{exp}");
    } else if exp >= 0 {
        let int = (exp as usize) + 1;
        if nd <= int {
            push(out, digits);
            for _ in nd..int {
                out.push('0');
            }
        } else {
            push(out, digits.get(..int).unwrap_or(&[]));
            out.push('.');
            push(out, digits.get(int..).unwrap_or(&[]));
        }
    } else {
        out.push_str("0.");
        for _ in 1..(-exp) {
            out.push('0');
        }
        push(out, digits);
    }
}

/// The 15 significant digits of `a > 0` rounded half to even, as
/// `{:.14e}` gives them, and the decimal exponent of the first. Between
/// 1e-300 and 1e15 they are found exactly with integers: `a = m·2^k`, so
/// `a·10^(14-e) = m·5^(14-e)·2^(14-e+k)`, whose integer part is the 15
/// digits and whose fraction decides the rounding ([`scaled`]). The
/// exponent `e` is first estimated from the binary one (`log10 2 ≈
/// 78913 / 2^18`, at most one off) and corrected by the digits' count.
/// Elsewhere they are read from `{:.14e}`.
fn digits15(a: f64) -> Option<([u8; 15], i32)> {
    use std::fmt::Write;
    const LOW: u64 = 100_000_000_000_000; // 10^14
    if (1e-300..1e15).contains(&a) {
        let bits = a.to_bits();
        let m = (bits & ((1u64 << 52) - 1)) | (1u64 << 52);
        // a = m·2^k2 with m in [2^52, 2^53), so floor(log2 a) = k2 + 52.
        let k2 = i32::try_from((bits >> 52) & 0x7ff).ok()? - 1075;
        let mut e = ((k2 + 52) * 78913).div_euclid(1 << 18);
        for _ in 0..3 {
            let k = u32::try_from(14 - e).ok()?;
            let (floor, frac) = scaled(m, k, k2)?;
            // The exponent is right when the integer part has 15 digits.
            if floor < LOW {
                e -= 1;
                continue;
            }
            if floor >= 10 * LOW {
                e += 1;
                continue;
            }
            let up = frac == std::cmp::Ordering::Greater
                || (frac == std::cmp::Ordering::Equal && floor % 2 == 1);
            let q = floor + u64::from(up);
            if q == 10 * LOW {
                // 9.99...95 rounds up to the next power of ten.
                return Some((*b"100000000000000", e + 1));
            }
            // q has 15 digits (10^14 <= q < 10^15).
            let mut d = [b'0'; 15];
            let mut v = q;
            for c in d.iter_mut().rev() {
                *c = b'0' + (v % 10) as u8;
                v /= 10;
            }
            return Some((d, e));
        }
        return None;
    }
    let mut buf = NumBuf::default();
    write!(buf, "{a:.14e}").ok()?;
    let text = buf.as_bytes();
    // `d.dddddddddddddde<exp>`.
    let epos = text.iter().position(|c| *c == b'e')?;
    let (mant, exp) = text.split_at(epos);
    let exp = std::str::from_utf8(exp.get(1..)?)
        .ok()?
        .parse::<i32>()
        .ok()?;
    let mut d = [b'0'; 15];
    let mut nd = 0;
    for &c in mant.iter().filter(|c| c.is_ascii_digit()) {
        *d.get_mut(nd)? = c;
        nd += 1;
    }
    (nd == 15).then_some((d, exp))
}

/// `m·10^k·2^k2` exactly: its integer part (`None` past 64 bits) and how
/// its fraction compares with one half. `m·5^k` is formed in 64-bit limbs
/// (13 hold `5^315·2^53`, the most a number above 1e-300 needs) and
/// shifted by `k + k2` bits.
fn scaled(m: u64, k: u32, k2: i32) -> Option<(u64, std::cmp::Ordering)> {
    use std::cmp::Ordering;
    const LIMBS: usize = 14;
    let mut limbs = [0u64; LIMBS];
    *limbs.get_mut(0)? = m;
    let mut len = 1;
    let mut left = k;
    while left > 0 {
        // 5^27 is the largest power of five below 2^64.
        let step = left.min(27);
        let f = u128::from(5u64.pow(step));
        let mut carry = 0u128;
        for l in limbs.iter_mut().take(len) {
            let v = u128::from(*l) * f + carry;
            *l = v as u64;
            carry = v >> 64;
        }
        if carry != 0 {
            *limbs.get_mut(len)? = carry as u64;
            len += 1;
        }
        left -= step;
    }
    let limb = |i: usize| limbs.get(i).copied().unwrap_or(0);
    let s = i64::from(k) + i64::from(k2);
    if s >= 0 {
        // An integer: it must fit in 64 bits after the shift.
        let s = u32::try_from(s).ok().filter(|s| *s < 64)?;
        let v = limb(0);
        return (len == 1 && v.leading_zeros() >= s).then_some((v << s, Ordering::Less));
    }
    let sh = usize::try_from(-s).ok()?;
    let (word, bit) = (sh / 64, sh % 64);
    if word >= LIMBS {
        return Some((0, Ordering::Less));
    }
    // The integer part: the bits from `sh` up, in one limb or two.
    let floor = if bit == 0 {
        limb(word)
    } else {
        (limb(word) >> bit) | (limb(word + 1) << (64 - bit))
    };
    let higher = if bit == 0 {
        (word + 1..LIMBS).any(|i| limb(i) != 0)
    } else {
        limb(word + 1) >> bit != 0 || (word + 2..LIMBS).any(|i| limb(i) != 0)
    };
    if higher {
        return None;
    }
    // The fraction against one half: the bit just below `sh`, then any
    // bit below that.
    let (hw, hb) = ((sh - 1) / 64, (sh - 1) % 64);
    let half = (limb(hw) >> hb) & 1 == 1;
    let below = limb(hw) & ((1u64 << hb) - 1) != 0 || (0..hw).any(|i| limb(i) != 0);
    let frac = match (half, below) {
        (false, _) => Ordering::Less,
        (true, false) => Ordering::Equal,
        (true, true) => Ordering::Greater,
    };
    Some((floor, frac))
}

/// A stack buffer for one number's text.
#[derive(Default)]
struct NumBuf {
    bytes: [u8; 32],
    len: usize,
}

impl NumBuf {
    fn as_bytes(&self) -> &[u8] {
        self.bytes.get(..self.len).unwrap_or(&[])
    }
}

impl std::fmt::Write for NumBuf {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let end = self.len + s.len();
        let dst = self.bytes.get_mut(self.len..end).ok_or(std::fmt::Error)?;
        dst.copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

/// `x` rounded to 15 significant digits (and `-0` to `0`); non-finite
/// values unchanged.
pub fn round15(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return if x == 0.0 { 0.0 } else { x };
    }
    format!("{x:.14e}").parse().unwrap_or(x)
}

/// The columns of a study's report: the params it sweeps or sets, each
/// stage's objective, forces (and stresses), joint components, the
/// residual and the status. The CSV, the table and Parquet share them.
pub fn study_header(model: &Model, params: &[ParamId]) -> Vec<String> {
    let mut head: Vec<String> = params
        .iter()
        .map(|p| model.params[*p].name.clone())
        .collect();
    for st in model.stages.values() {
        let (u, _) = st.objective.report_unit();
        head.push(format!("{}.objective_{}", st.name, u.to_lowercase()));
    }
    for el in model.elements.values() {
        if el.is_actuator() {
            let u = if actuator_unit(model, el) == "N*m" {
                "nm"
            } else {
                "n"
            };
            head.push(format!("{}.value_{u}", el.name));
            head.push(format!("{}.control", el.name));
            continue;
        }
        head.push(format!("{}.force_n", el.name));
        if el.pcsa.is_some() {
            head.push(format!("{}.stress_mpa", el.name));
        }
    }
    for jt in model.joints.values() {
        for c in ["x", "y", "z"] {
            head.push(format!("{}.{c}_n", jt.name));
        }
    }
    for jt in model.joints.values().filter(|j| j.kind.carries_moment()) {
        for c in ["mx", "my", "mz"] {
            head.push(format!("{}.{c}_nm", jt.name));
        }
    }
    for j in &crate::netmoment::with_side(model) {
        for c in ["mx", "my", "mz"] {
            head.push(format!("{}.net_{c}_nm", model.joints[*j].name));
        }
    }
    head.push("equilibrium_residual_n".into());
    head.push("status".into());
    head
}

/// The numbers of one solved posture in the columns of [`study_header`]
/// (all but the status), unrounded.
pub fn study_numbers(model: &Model, params: &[ParamId], sol: &Solution) -> Vec<f64> {
    let mut f = Vec::new();
    for p in params {
        f.push(sol.params.get(p.idx()).copied().unwrap_or(f64::NAN));
    }
    for st in &sol.stages {
        f.push(st.objective);
    }
    for (e, el) in model.elements.iter() {
        f.push(sol.force(e));
        if el.is_actuator() {
            f.push(sol.activation(e).unwrap_or(f64::NAN));
            continue;
        }
        if el.pcsa.is_some() {
            f.push(sol.stress(e).unwrap_or(0.0));
        }
    }
    for j in &sol.joints {
        f.extend(j.iter().copied());
    }
    for m in sol.moments.iter().flatten() {
        f.extend(m.iter().copied());
    }
    for j in crate::netmoment::with_side(model) {
        f.extend(sol.net_moment(j).unwrap_or([f64::NAN; 3]));
    }
    f.push(sol.residual);
    f
}

/// A solved posture's status: the weakest stage status, `almost_solved`
/// when any stage met only the reduced tolerances.
pub fn study_status(sol: &Solution) -> &str {
    sol.stages
        .iter()
        .map(|s| s.status.as_str())
        .find(|s| *s != "solved")
        .unwrap_or("solved")
}

/// The cells of a study's report, numbers written by `num`; a failed
/// posture has empty cells and its message as status.
fn study_cells(
    model: &Model,
    params: &[ParamId],
    rows: &[Result<Solution, String>],
    num: fn(f64) -> String,
) -> (Vec<String>, Vec<Vec<String>>) {
    use rayon::prelude::*;
    let head = study_header(model, params);
    // The rows are formatted in parallel (in order): for a long study the
    // numbers' text is a good part of the work after the solves.
    let out = rows
        .par_iter()
        .map(|r| {
            let mut f: Vec<String> = Vec::new();
            match r {
                Ok(sol) => {
                    f.extend(study_numbers(model, params, sol).into_iter().map(num));
                    f.push(study_status(sol).into());
                }
                Err(msg) => {
                    let n = head.len() - 1;
                    f.extend(std::iter::repeat_n(String::new(), n));
                    f.push(msg.clone());
                }
            }
            f
        })
        .collect();
    (head, out)
}

/// The column that labels each posture of a table-driven study: its name
/// (`time`, in s, or `row`) and one value per posture.
pub type RowKey<'a> = Option<(&'a str, &'a [f64])>;

/// [`study_cells`] with the key column first, when there is one (a failed
/// posture keeps its key).
fn keyed_cells(
    model: &Model,
    params: &[ParamId],
    rows: &[Result<Solution, String>],
    key: RowKey<'_>,
    num: fn(f64) -> String,
) -> (Vec<String>, Vec<Vec<String>>) {
    let (mut head, mut cells) = study_cells(model, params, rows, num);
    if let Some((name, vals)) = key {
        head.insert(0, name.to_string());
        for (i, row) in cells.iter_mut().enumerate() {
            row.insert(0, vals.get(i).map_or(String::new(), |v| num(*v)));
        }
    }
    (head, cells)
}

/// A study as CSV: a header, then one row per posture (see
/// [`study_cells`]); `params` are the params the study sweeps or sets.
pub fn study_csv(model: &Model, params: &[ParamId], rows: &[Result<Solution, String>]) -> String {
    study_csv_keyed(model, params, rows, None)
}

/// How a study's postures were answered, the `"solver"` object of `pelv
/// run --format json` (docs/language.md section 8): postures, those whose
/// every stage was certified on the fast path (`certified`) or whose every
/// answer passed the certificate (`answers_certified`), those where a
/// stage fell back to Clarabel, and the stage solves of each kind.
pub fn solver_summary(run: &crate::study::StudyRun) -> Value {
    json!({
        "postures": run.solutions.len(),
        "certified": run.postures_certified(),
        "answers_certified": run.answers_certified(),
        "fell_back": run.postures_fell_back(),
        "stage_solves_certified": run.certified,
        "stage_solves_fell_back": run.fallbacks,
    })
}

/// [`study_csv`] with the time or row of each posture first.
pub fn study_csv_keyed(
    model: &Model,
    params: &[ParamId],
    rows: &[Result<Solution, String>],
    key: RowKey<'_>,
) -> String {
    study_csv_lines(model, params, rows, key).concat()
}

/// The lines of [`study_csv_keyed`], each with its newline: the header,
/// then one per posture. A caller writing them to a file need not join
/// them first (a 1,001-posture pelvis study is 2.4 MB of text).
pub fn study_csv_lines(
    model: &Model,
    params: &[ParamId],
    rows: &[Result<Solution, String>],
    key: RowKey<'_>,
) -> Vec<String> {
    use rayon::prelude::*;
    let mut head = study_header(model, params);
    if let Some((name, _)) = key {
        head.insert(0, name.to_string());
    }
    // The cells of `study_cells` written straight into each line (numbers
    // never need quoting), the lines in parallel and in order.
    let line = |i: usize, r: &Result<Solution, String>| {
        let mut s = String::with_capacity(16 * head.len());
        if let Some((_, vals)) = key {
            if let Some(v) = vals.get(i) {
                push_csv_num(&mut s, *v);
            }
            s.push(',');
        }
        match r {
            Ok(sol) => {
                for v in study_numbers(model, params, sol) {
                    push_csv_num(&mut s, v);
                    s.push(',');
                }
                s.push_str(&csv_field(study_status(sol)));
            }
            Err(msg) => {
                let n = head.len() - 1 - usize::from(key.is_some());
                s.extend(std::iter::repeat_n(',', n));
                s.push_str(&csv_field(msg));
            }
        }
        s.push('\n');
        s
    };
    let fields: Vec<String> = head.iter().map(|h| csv_field(h)).collect();
    let mut first = fields.join(",");
    first.push('\n');
    let mut lines = Vec::with_capacity(rows.len() + 1);
    lines.push(first);
    lines.par_extend(rows.par_iter().enumerate().map(|(i, r)| line(i, r)));
    lines
}

/// A study as an aligned text table (`pelv run --format table`): the
/// columns of the CSV, numbers to six significant digits as in
/// `solve`'s table, each column as wide as its widest cell.
pub fn study_table(model: &Model, params: &[ParamId], rows: &[Result<Solution, String>]) -> String {
    study_table_keyed(model, params, rows, None)
}

/// [`study_table`] with the time or row of each posture first.
pub fn study_table_keyed(
    model: &Model,
    params: &[ParamId],
    rows: &[Result<Solution, String>],
    key: RowKey<'_>,
) -> String {
    let (head, cells) = keyed_cells(model, params, rows, key, fmt_sig);
    let widths: Vec<usize> = (0..head.len())
        .map(|i| {
            std::iter::once(&head)
                .chain(&cells)
                .filter_map(|r| r.get(i))
                .map(|c| c.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut s = String::new();
    for line in std::iter::once(&head).chain(&cells) {
        let mut text = String::new();
        for (i, c) in line.iter().enumerate() {
            if i > 0 {
                text.push_str("  ");
            }
            let w = widths.get(i).copied().unwrap_or(0);
            if i + 1 == line.len() {
                // The status (or a failure's message) last, unpadded.
                text.push_str(c);
            } else {
                let _ = write!(text, "{c:>w$}");
            }
        }
        s.push_str(text.trim_end());
        s.push('\n');
    }
    s
}

/// The entries of column `c` of a CSC matrix: (row, value).
fn column(
    m: &clarabel::algebra::CscMatrix<f64>,
    c: usize,
) -> impl Iterator<Item = (usize, f64)> + '_ {
    let a = m.colptr.get(c).copied().unwrap_or(0);
    let b = m.colptr.get(c + 1).copied().unwrap_or(a);
    let rows = m.rowval.get(a..b).unwrap_or(&[]);
    let vals = m.nzval.get(a..b).unwrap_or(&[]);
    rows.iter().copied().zip(vals.iter().copied())
}

/// The deterministic snapshot text of one lowered stage.
pub fn problem_text(model: &Model, lay: &Layout, p: &StageProblem) -> String {
    let mut s = String::new();
    let soc = p
        .cones
        .iter()
        .filter(|c| matches!(c, Cone::SecondOrder(_)))
        .count();
    let pow = p
        .cones
        .iter()
        .filter(|c| matches!(c, Cone::Power(_)))
        .count();
    let mut conic = String::new();
    if soc > 0 {
        let _ = write!(conic, ", {soc} second-order cones");
    }
    if pow > 0 {
        let _ = write!(conic, ", {pow} power cones");
    }
    let _ = writeln!(
        s,
        "stage {} ({:?}): {} columns, {} rows ({} zero, {} nonnegative{conic}), {} nonzeros in A, {} in P",
        p.name,
        p.kind,
        p.cols.len(),
        p.rows.len(),
        p.n_zero,
        p.n_nonneg,
        p.a.nzval.len(),
        p.p.nzval.len()
    );
    let _ = writeln!(
        s,
        "scales: f0 = {} N, l0 = {} m",
        fmt_num(lay.f0),
        fmt_num(lay.l0)
    );
    let _ = writeln!(s, "columns:");
    let _ = model;
    for (i, c) in p.cols.iter().enumerate() {
        let q = p.q.get(i).copied().unwrap_or(0.0);
        let _ = writeln!(s, "  c{i:<4} {:<32} [{}] q={}", c.name, c.unit, fmt_num(q));
    }
    // Rows with their entries, read from the CSC columns.
    let mut by_row: Vec<Vec<(usize, f64)>> = vec![Vec::new(); p.rows.len()];
    for c in 0..p.a.n {
        for (r, v) in column(&p.a, c) {
            if let Some(row) = by_row.get_mut(r) {
                row.push((c, v));
            }
        }
    }
    let _ = writeln!(s, "rows:");
    for (i, r) in p.rows.iter().enumerate() {
        let cone = p.cone_word(i);
        let entries: Vec<String> = by_row
            .get(i)
            .map(|v| {
                v.iter()
                    .map(|(c, x)| format!("c{c}:{}", fmt_num(*x)))
                    .collect()
            })
            .unwrap_or_default();
        let _ = writeln!(
            s,
            "  r{i:<4} {:<36} {cone} {:<12} | {}",
            r.name,
            fmt_num(p.b.get(i).copied().unwrap_or(0.0)),
            entries.join(" ")
        );
    }
    let powers: Vec<String> = p
        .cones
        .iter()
        .filter_map(|c| match c {
            Cone::Power(a) => Some(fmt_num(*a)),
            _ => None,
        })
        .collect();
    if !powers.is_empty() {
        let _ = writeln!(s, "power cone exponents: {}", powers.join(" "));
    }
    if !p.p.nzval.is_empty() {
        let _ = writeln!(s, "P (upper triangle):");
        for c in 0..p.p.n {
            for (r, v) in column(&p.p, c) {
                let _ = writeln!(s, "  c{r},c{c} {}", fmt_num(v));
            }
        }
    }
    s
}

#[derive(Serialize)]
struct JsonProblem<'a> {
    stage: &'a str,
    kind: ProblemKind,
    columns: Vec<&'a str>,
    rows: Vec<&'a str>,
    zero_rows: usize,
    cones: &'a [Cone],
    #[serde(rename = "P")]
    p: &'a clarabel::algebra::CscMatrix<f64>,
    q: &'a [f64],
    #[serde(rename = "A")]
    a: &'a clarabel::algebra::CscMatrix<f64>,
    b: &'a [f64],
}

pub fn problem_json(p: &StageProblem) -> Value {
    serde_json::to_value(JsonProblem {
        stage: &p.name,
        kind: p.kind,
        columns: p.cols.iter().map(|c| c.name.as_str()).collect(),
        rows: p.rows.iter().map(|r| r.name.as_str()).collect(),
        zero_rows: p.n_zero,
        cones: &p.cones,
        p: &p.p,
        q: &p.q,
        a: &p.a,
        b: &p.b,
    })
    .unwrap_or(Value::Null)
}

/// Clarabel's own JSON problem format (`P q A b cones settings`), which its
/// other interfaces load with `load_from_file`.
pub fn problem_clarabel_json(p: &StageProblem) -> String {
    #[derive(Serialize)]
    #[allow(non_snake_case)]
    struct Data<'a> {
        P: &'a clarabel::algebra::CscMatrix<f64>,
        q: &'a [f64],
        A: &'a clarabel::algebra::CscMatrix<f64>,
        b: &'a [f64],
        cones: Vec<clarabel::solver::SupportedConeT<f64>>,
        settings: clarabel::solver::DefaultSettings<f64>,
    }
    // JSON has no infinity: serde writes the default `time_limit` (inf) as
    // null, which `load_from_file` rejects. Clarabel's own `save_to_file`
    // writes f64::MAX instead and reads it back as inf; do the same.
    let mut settings = crate::solve::settings();
    if settings.time_limit.is_infinite() {
        settings.time_limit = f64::MAX;
    }
    serde_json::to_string(&Data {
        P: &p.p,
        q: &p.q,
        A: &p.a,
        b: &p.b,
        cones: crate::solve::cones(p),
        settings,
    })
    .unwrap_or_default()
}

fn mps_name(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Free MPS with a QUADOBJ section for QPs. Row and column names are the
/// problem's own, made unique with their index. All columns are free
/// (bounds are rows), so the file means exactly the lowered problem. A
/// stage with a second-order or power cone is E0405: MPS cannot hold it.
pub fn problem_mps(model: &Model, p: &StageProblem) -> Result<String, Diagnostic> {
    if !p.is_polyhedral() {
        let what = if p.cones.iter().any(|c| matches!(c, Cone::Power(_))) {
            "a power cone (a sum of powers other than 1 and 2)"
        } else {
            "a second-order cone (a norm or a friction cone)"
        };
        return Err(Diagnostic::error(
            "E0405",
            format!("stage `{}` needs {what}, which MPS cannot hold", p.name),
            model.stages[p.stage].span,
        )
        .with_label("this stage is not an LP or a QP")
        .with_help("export it with `--emit clarabel-json`, which keeps every cone"));
    }
    let mut s = String::new();
    let rn: Vec<String> = p
        .rows
        .iter()
        .enumerate()
        .map(|(i, r)| format!("R{i}_{}", mps_name(&r.name)))
        .collect();
    let cn: Vec<String> = p
        .cols
        .iter()
        .enumerate()
        .map(|(i, c)| format!("C{i}_{}", mps_name(&c.name)))
        .collect();
    let _ = writeln!(s, "NAME {}", mps_name(&p.name));
    let _ = writeln!(s, "ROWS\n N obj");
    for (i, n) in rn.iter().enumerate() {
        let _ = writeln!(s, " {} {n}", if i < p.n_zero { "E" } else { "L" });
    }
    let _ = writeln!(s, "COLUMNS");
    for (c, name) in cn.iter().enumerate() {
        let q = p.q.get(c).copied().unwrap_or(0.0);
        if q != 0.0 {
            let _ = writeln!(s, " {name} obj {q:e}");
        }
        for (r, v) in column(&p.a, c) {
            let _ = writeln!(s, " {name} {} {v:e}", rn.get(r).map_or("?", String::as_str));
        }
    }
    let _ = writeln!(s, "RHS");
    for (i, n) in rn.iter().enumerate() {
        let v = p.b.get(i).copied().unwrap_or(0.0);
        if v != 0.0 {
            let _ = writeln!(s, " rhs {n} {v:e}");
        }
    }
    let _ = writeln!(s, "BOUNDS");
    for n in &cn {
        let _ = writeln!(s, " FR bnd {n}");
    }
    if !p.p.nzval.is_empty() {
        let _ = writeln!(s, "QUADOBJ");
        for c in 0..p.p.n {
            for (r, v) in column(&p.p, c) {
                let _ = writeln!(
                    s,
                    " {} {} {v:e}",
                    cn.get(r).map_or("?", String::as_str),
                    cn.get(c).map_or("?", String::as_str)
                );
            }
        }
    }
    let _ = writeln!(s, "ENDATA");
    Ok(s)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    use super::*;

    /// xorshift64*: a fixed stream of bit patterns.
    fn bits(seed: &mut u64) -> u64 {
        *seed ^= *seed >> 12;
        *seed ^= *seed << 25;
        *seed ^= *seed >> 27;
        seed.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    #[test]
    fn csv_numbers_match_the_rounded_shortest_text() {
        let mut cases: Vec<f64> = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.15,
            0.05 * 3.0,
            1e-6,
            9.99999999999999e-7,
            1e15,
            999999999999999.4,
            999999999999999.6,
            9.999999999999995,
            0.1 + 0.2,
            123456.0,
            1.5e-13,
            2.5e20,
            -7.25e-9,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            1e300,
            1e-300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            100.0,
            1e14,
            12345678901234567.0,
        ];
        // Next to powers of ten and to rounding ties, with their
        // neighbouring doubles.
        for j in -10..17 {
            for d in [
                1.0,
                9.999999999999995,
                9.99999999999999,
                5.0,
                1.000000000000005,
                2.5,
            ] {
                let x: f64 = d * 10f64.powi(j);
                for b in [x.to_bits() - 1, x.to_bits(), x.to_bits() + 1] {
                    cases.push(f64::from_bits(b));
                    cases.push(-f64::from_bits(b));
                }
            }
        }
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..200_000 {
            // Any bit pattern, and values of the magnitudes a report holds.
            cases.push(f64::from_bits(bits(&mut seed)));
            let u = (bits(&mut seed) >> 11) as f64 / (1u64 << 53) as f64;
            let e = (bits(&mut seed) % 40) as i32 - 20;
            cases.push((u - 0.5) * 10f64.powi(e));
        }
        for x in cases {
            assert_eq!(
                fmt_csv(x),
                fmt_csv_by_parsing(x),
                "{x:e} ({:#x})",
                x.to_bits()
            );
        }
    }
}
