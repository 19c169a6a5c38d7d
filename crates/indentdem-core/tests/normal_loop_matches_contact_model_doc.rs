//! The normal law reproduces, case by case, "Cases every implementation must pass" of
//! CONTACT-MODEL.md for two spheres of 1 mm diameter (R* = 0.25 mm) with the paper's
//! k_e = 1e6, k_p = 1e5, k_cp = 1e4 N/m and Γ = 2 J/m², no damping. Every value the
//! document prints is checked to the digits it prints (within half a unit of its last
//! digit, i.e. ≤ 6e-8 relative for the 7-digit values) and against the closed form
//! evaluated in 30-digit arithmetic (relative 1e-12). The work of a load–unload cycle is
//! checked three ways: a formula, the area of the polygon of the loop, and a trapezoid
//! integral of `PashaNormal::trace`. A failure means `PashaNormal` no longer implements
//! the documented law: a branch boundary moved, the pull-off growth
//! f_cp = f_ce + k_cp·δ_p changed, the snap-in at creation or the deletion rule broke, or
//! reloading no longer retraces the elastic line.

use indentdem_core::contact::pasha2014::{jkr_pull_off, validated_law, Branch, PashaNormal};

const UM: f64 = 1e-6;
const NM: f64 = 1e-9;

/// The closed form of each quantity, evaluated with 30 significant digits (mpmath).
mod exact {
    pub const F_CE: f64 = 2.356_194_490_192_344_928_85e-3;
    pub const SNAP_IN: f64 = -2.094_395_102_393_195_492_31e-3;
    // δ_max = 1 µm (case 2 and 3)
    pub const F_MAX: f64 = 97.905_604_897_606_804_507_7e-3;
    pub const DELTA_P: f64 = 0.902_094_395_102_393_195_49e-6;
    pub const F_CP: f64 = 11.377_138_441_216_276_883_8e-3;
    pub const DELTA_CP: f64 = 0.890_717_256_661_176_918_61e-6;
    pub const DELTA_FP: f64 = 0.885_660_750_687_303_017_77e-6;
    pub const F_DETACH: f64 = -6.320_632_467_342_376_046_54e-3;
    pub const CYCLE_WORK: f64 = 4.322_231_524_414_064_960_34e-8;
    // δ_max = 0 (case 6)
    pub const DELTA_P0: f64 = 2.094_395_102_393_195_492_31e-9;
    pub const F_CP0: f64 = 2.377_138_441_216_276_883_77e-3;
    pub const DELTA_CP0: f64 = -0.282_743_338_823_081_391_46e-9;
    pub const DELTA_FP0: f64 = -1.339_249_312_696_982_228_69e-9;
}

fn law() -> PashaNormal {
    validated_law(1.0e6, 1.0e5, 1.0e4, 2.0, 0.5e-3, 0.5e-3).expect("paper parameters are valid")
}

/// `actual` agrees with the number the document prints (`printed`, e.g. "97.906e-3") to
/// within half a unit of its last printed digit.
fn assert_printed(what: &str, actual: f64, printed: &str) {
    let (mantissa, exp) = printed.split_once('e').unwrap_or((printed, "0"));
    let decimals = mantissa.split_once('.').map_or(0, |(_, d)| d.len()) as i32;
    let tol = 0.5 * 10f64.powi(exp.parse::<i32>().unwrap() - decimals);
    let value: f64 = printed.parse().unwrap();
    assert!(
        (actual - value).abs() <= tol * (1.0 + 1e-9),
        "{what} = {actual:e}, the document prints {printed} (±{tol:e})"
    );
}

fn assert_exact(what: &str, actual: f64, exact: f64) {
    assert!((actual - exact).abs() <= 1e-12 * exact.abs(), "{what} = {actual:e}, closed form {exact:e}");
}

/// `n` evenly spaced overlaps from `a` to `b`, both included.
fn ramp(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|k| a + (b - a) * k as f64 / n as f64).collect()
}

fn path(legs: &[(f64, f64)], n: usize) -> Vec<f64> {
    let mut p = Vec::new();
    for &(a, b) in legs {
        let r = ramp(a, b, n);
        p.extend(if p.is_empty() { &r[..] } else { &r[1..] });
    }
    p
}

fn trapezoid(d: &[f64], f: &[f64]) -> f64 {
    (1..d.len()).map(|k| 0.5 * (f[k] + f[k - 1]) * (d[k] - d[k - 1])).sum()
}

/// Signed shoelace area of a closed polygon in the (δ, f) plane, clockwise positive.
fn polygon_area(v: &[(f64, f64)]) -> f64 {
    let n = v.len();
    -(0..n).map(|k| v[k].0 * v[(k + 1) % n].1 - v[(k + 1) % n].0 * v[k].1).sum::<f64>() / 2.0
}

#[test]
fn pull_off_force_of_two_one_millimetre_spheres() {
    assert_exact("f_ce", jkr_pull_off(0.25e-3, 2.0), exact::F_CE);
    assert_printed("f_ce", jkr_pull_off(0.25e-3, 2.0), "2.356e-3");
    assert_eq!(law().f_ce, jkr_pull_off(0.25e-3, 2.0), "validated_law uses R* = (1/R1 + 1/R2)^-1");
    assert_eq!((law().k_e, law().k_p, law().k_cp), (1.0e6, 1.0e5, 1.0e4));
}

#[test]
fn case1_first_touch_snaps_in_to_minus_eight_ninths_f_ce() {
    let f = law().trace(&[-2.0 * NM, -1e-15, 0.0]);
    assert_eq!(&f[..2], &[0.0, 0.0], "no force before first touch");
    assert_exact("snap-in force", f[2], exact::SNAP_IN);
    assert_printed("snap-in force", f[2], "-2.0944e-3");
}

#[test]
fn case2_loading_to_one_micron_follows_the_plastic_line() {
    let l = law();
    let d = ramp(0.0, UM, 1000);
    let f = l.trace(&d);
    for (&di, &fi) in d.iter().zip(&f) {
        let line = 1.0e5 * di + exact::SNAP_IN;
        assert!((fi - line).abs() <= 1e-12 * exact::F_MAX, "loading at δ = {di:e}: f = {fi:e}, k_p line {line:e}");
    }
    assert_exact("f_max", f[1000], exact::F_MAX);
    assert_printed("f_max", f[1000], "97.906e-3");
    assert_exact("lines(1 µm).f_max", l.lines(UM).f_max, exact::F_MAX);
    let mut delta_max = 0.0;
    assert_eq!(l.force(UM, &mut delta_max).branch, Branch::Loading);
    assert_eq!(delta_max, UM, "loading records δ_max");
}

#[test]
fn case3_unloading_lines_from_one_micron() {
    let l = law().lines(UM);
    assert_exact("δ_p", l.delta_p, exact::DELTA_P);
    assert_printed("δ_p", l.delta_p, "0.9020944e-6");
    assert_exact("f_cp", l.f_cp, exact::F_CP);
    assert_printed("f_cp", l.f_cp, "11.37714e-3");
    assert_exact("δ_cp", l.delta_cp, exact::DELTA_CP);
    assert_printed("δ_cp", l.delta_cp, "0.8907173e-6");
    assert_exact("δ_fp", l.delta_fp, exact::DELTA_FP);
    assert_printed("δ_fp", l.delta_fp, "0.8856608e-6");

    // The same values along an unloading path, through `force` (branches) and `trace`.
    let law = law();
    let at = |delta: f64| {
        let mut delta_max = UM;
        law.force(delta, &mut delta_max)
    };
    assert!(at(l.delta_p).force.abs() <= 1e-12 * exact::F_MAX, "zero force at δ_p");
    assert_eq!(at(0.95 * UM).branch, Branch::Elastic);
    assert_exact("f(δ_cp)", at(l.delta_cp).force, -exact::F_CP);
    assert_eq!(at(l.delta_cp).branch, Branch::Elastic);
    assert_eq!(at(0.5 * (l.delta_cp + l.delta_fp)).branch, Branch::Adhesive);
    let detach = at(l.delta_fp);
    assert_eq!(detach.branch, Branch::Adhesive, "δ_fp itself is still attached");
    assert_exact("f(δ_fp)", detach.force, exact::F_DETACH);
    assert_exact("f(δ_fp) / f_cp", detach.force / l.f_cp, -5.0 / 9.0);
    assert_printed("f(δ_fp)", detach.force, "-6.3206e-3");
    let below = at(l.delta_fp - 1e-15);
    assert_eq!(
        (below.force, below.branch, below.delete),
        (0.0, Branch::Detached, false),
        "detached, record kept (δ > 0)"
    );

    let d = [0.0, 0.5 * UM, UM, l.delta_p, l.delta_cp, l.delta_fp, l.delta_fp - 1e-15];
    let f = law.trace(&d);
    assert_exact("trace f_max", f[2], exact::F_MAX);
    assert!(f[3].abs() <= 1e-12 * exact::F_MAX);
    assert_exact("trace −f_cp", f[4], -exact::F_CP);
    assert_exact("trace detach", f[5], exact::F_DETACH);
    assert_eq!(f[6], 0.0);
}

#[test]
fn case4_reloading_retraces_and_joins_the_plastic_line_above_delta_max() {
    let law = law();
    let l = law.lines(UM);
    let down = ramp(UM, 0.5 * UM, 5000); // unloading through elastic, adhesive and detached
    let up: Vec<f64> = down.iter().rev().cloned().collect();
    let mut d = ramp(0.0, UM, 1000);
    d.extend(&down[1..]);
    d.extend(&up[1..]);
    let f = law.trace(&d);
    let (f_down, f_up) = (&f[1000..6001], &f[6000..]);
    for k in 0..=5000 {
        assert_eq!(f_up[5000 - k], f_down[k], "reloading at δ = {:e} does not retrace the unloading line", down[k]);
    }
    // Partial unload to a point of the adhesive branch and back.
    let mid = 0.5 * (l.delta_cp + l.delta_fp);
    let f2 = law.trace(&[0.0, UM, 0.95 * UM, mid, 0.95 * UM, UM]);
    assert_eq!(f2[4], f2[2], "elastic line retraced after a dip into the adhesive branch");
    assert_exact("back at δ_max", f2[5], exact::F_MAX);
    // Above δ_max the contact follows the k_p line again and δ_max grows.
    let f3 = law.trace(&[0.0, UM, 0.9 * UM, 1.2 * UM, 1.1 * UM]);
    assert!((f3[3] - (1.0e5 * 1.2 * UM + exact::SNAP_IN)).abs() <= 1e-12 * f3[3]);
    let l12 = law.lines(1.2 * UM);
    assert!((f3[4] - 1.0e6 * (1.1 * UM - l12.delta_p)).abs() <= 1e-12 * f3[3], "unloading from the new δ_max");
}

#[test]
fn case5_work_of_one_cycle_equals_the_area_between_the_branches() {
    let law = law();
    let l = law.lines(UM);
    let a = -exact::SNAP_IN;
    // Formula: ∫ f dδ along 0 → δ_max (k_p line) → δ_cp (elastic) → δ_fp (adhesive) → 0 (no force).
    let (k_p, k_e, m) = (1.0e5, 1.0e6, UM);
    let formula = 0.5 * k_p * m * m - a * m
        + (l.f_cp * l.f_cp - l.f_max * l.f_max) / (2.0 * k_e)
        + 28.0 / 81.0 * l.f_cp * l.f_cp / k_e;
    assert_exact("closed-form work", formula, exact::CYCLE_WORK);
    // The loop is a polygon: the area it encloses.
    let loop_vertices = [
        (0.0, 0.0),
        (0.0, -a),
        (m, l.f_max),
        (l.delta_cp, -l.f_cp),
        (l.delta_fp, -5.0 / 9.0 * l.f_cp),
        (l.delta_fp, 0.0),
    ];
    assert_exact("polygon area", polygon_area(&loop_vertices), exact::CYCLE_WORK);
    // Trapezoid integral of the traced force over a finely sampled path (1e-12 m steps).
    let d = path(&[(-10.0 * NM, 0.0), (0.0, m), (m, -10.0 * NM)], 1_000_000);
    let w = trapezoid(&d, &law.trace(&d));
    assert!((w - formula).abs() <= 1e-6 * formula, "traced work {w:e} J vs closed form {formula:e} J");

    // The never-loaded contact (case 6): touch, pull apart until it detaches at a gap.
    let l0 = law.lines(0.0);
    let neck =
        [(0.0, 0.0), (0.0, -a), (l0.delta_cp, -l0.f_cp), (l0.delta_fp, -5.0 / 9.0 * l0.f_cp), (l0.delta_fp, 0.0)];
    let area0 = polygon_area(&neck);
    let d0 = path(&[(-3.0 * NM, 0.0), (0.0, -3.0 * NM), (-3.0 * NM, 0.0)], 1_000_000);
    let w0 = trapezoid(&d0, &law.trace(&d0));
    assert!(area0 > 0.0 && (w0 - area0).abs() <= 1e-5 * area0, "neck work {w0:e} J vs polygon area {area0:e} J");
}

#[test]
fn case6_never_loaded_contact_detaches_at_a_gap() {
    let law = law();
    let l = law.lines(0.0);
    assert_exact("δ_p", l.delta_p, exact::DELTA_P0);
    assert_printed("δ_p", l.delta_p, "2.094395e-9");
    assert_exact("f_cp", l.f_cp, exact::F_CP0);
    assert_printed("f_cp", l.f_cp, "2.377138e-3");
    assert_exact("δ_cp", l.delta_cp, exact::DELTA_CP0);
    assert_printed("δ_cp", l.delta_cp, "-0.2827433e-9");
    assert_exact("δ_fp", l.delta_fp, exact::DELTA_FP0);
    assert_printed("δ_fp", l.delta_fp, "-1.339249e-9");

    // Touch, then separate: the force reaches −f_cp at δ_cp and detaches at −(5/9)·f_cp.
    let d = [-1.0 * NM, 0.0, l.delta_cp, 0.5 * (l.delta_cp + l.delta_fp), l.delta_fp, l.delta_fp - 1e-18];
    let f = law.trace(&d);
    assert_eq!(f[0], 0.0);
    assert_exact("snap-in", f[1], exact::SNAP_IN);
    assert_exact("f(δ_cp)", f[2], -exact::F_CP0);
    assert!(f[3] > -exact::F_CP0 && f[3] < -5.0 / 9.0 * exact::F_CP0, "adhesive branch between −f_cp and −5/9 f_cp");
    assert_exact("f(δ_fp)", f[4], -5.0 / 9.0 * exact::F_CP0);
    assert_eq!(f[5], 0.0, "detached below δ_fp");
    let fine = law.trace(&ramp(0.0, -2.0 * NM, 200_000));
    let min = fine.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(
        (min + exact::F_CP0).abs() <= 1.0e6 * 1e-14,
        "largest pull {min:e} N, expected −f_cp (to k_e × sample step)"
    );
}

#[test]
fn case7_force_is_continuous_except_at_snap_in_and_detachment() {
    let law = law();
    let l = law.lines(UM);
    let h = 1e-12;
    let d = path(&[(-5.0 * NM, UM), (UM, -5.0 * NM), (-5.0 * NM, 0.3 * UM), (0.3 * UM, -5.0 * NM)], 1_000_000);
    let f = law.trace(&d);
    let mut jumps = Vec::new();
    for k in 1..d.len() {
        // Along a line of slope ≤ k_e the force changes by at most k_e·|Δδ| (plus round-off).
        if (f[k] - f[k - 1]).abs() > 1.0e6 * (d[k] - d[k - 1]).abs() * (1.0 + 1e-6) + 1e-15 {
            jumps.push((d[k - 1], d[k], f[k] - f[k - 1]));
        }
    }
    let l2 = law.lines(0.3 * UM);
    let at = |jump: &(f64, f64, f64), x: f64| jump.0.min(jump.1) <= x && x <= jump.0.max(jump.1);
    let expected = [
        (0.0, exact::SNAP_IN),
        (l.delta_fp, 5.0 / 9.0 * l.f_cp),
        (0.0, exact::SNAP_IN),
        (l2.delta_fp, 5.0 / 9.0 * l2.f_cp),
    ];
    assert_eq!(jumps.len(), expected.len(), "jumps found (first 8): {:?}", &jumps[..jumps.len().min(8)]);
    for (j, (x, size)) in jumps.iter().zip(expected) {
        assert!(at(j, x), "jump {j:?} is not at δ = {x:e}");
        assert!((j.2 - size).abs() <= 1.0e6 * h, "jump {j:?}: expected size {size:e} (plus at most k_e·h)");
    }
}

#[test]
fn record_is_deleted_below_zero_gap_and_a_new_contact_snaps_in_on_re_touch() {
    let law = law();
    let l = law.lines(UM);
    // Between δ_fp (> 0 after plastic flattening) and 0 the record is kept but carries no force.
    for delta in [0.5 * UM, 1e-15, 0.0] {
        let mut delta_max = UM;
        let n = law.force(delta, &mut delta_max);
        assert_eq!((n.force, n.branch, n.delete), (0.0, Branch::Detached, false), "δ = {delta:e}");
    }
    let mut delta_max = UM;
    assert!(law.force(-1e-15, &mut delta_max).delete, "the record is deleted at a gap when δ_fp > 0");

    let d = [0.0, UM, l.delta_fp - NM, 0.0, -1.0 * NM, -0.5 * NM, 0.0, 0.5 * UM];
    let f = law.trace(&d);
    assert_eq!((f[2], f[3], f[4], f[5]), (0.0, 0.0, 0.0, 0.0), "no force after detachment");
    assert_exact("re-touch snaps in", f[6], exact::SNAP_IN);
    let fresh = 1.0e5 * 0.5 * UM + exact::SNAP_IN;
    assert!(
        (f[7] - fresh).abs() <= 1e-12 * fresh,
        "a new contact loads on the k_p line from δ_max = 0: {:e} vs {fresh:e}",
        f[7]
    );

    // A never-loaded contact (δ_fp < 0) is deleted below δ_fp: coming back to a gap
    // between δ_fp and 0 gives no force (no neck without a new touch).
    let l0 = law.lines(0.0);
    let f0 = law.trace(&[0.0, l0.delta_fp - 0.1 * NM, 0.5 * l0.delta_fp, 0.0]);
    assert_eq!((f0[1], f0[2]), (0.0, 0.0));
    assert_exact("re-touch snaps in", f0[3], exact::SNAP_IN);
}
