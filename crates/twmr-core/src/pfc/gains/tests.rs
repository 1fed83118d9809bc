//! Unit tests of the PFC gains (eq. 18-36): closed forms against direct
//! products and sums, the gains against a direct computation and an exact
//! rational reference, and the error cases. They use the module's private
//! caches, so they sit beside it rather than in `tests/`.

// Works whether or not the crate is `no_std`.
extern crate std;

use super::*;
use nalgebra::SMatrix;

/// Reference robot (docs/model.md section 4).
const TS: f64 = 1e-3;
const A1: f64 = 49.05;
const DEN: f64 = 6.8; // 0.1 * 18.0 + 5.0
const M33_SPADO: f64 = 2.765;
const M33_PLANT: f64 = 3.265; // m33 + R_w m13
const B1: f64 = -15.70;

fn reference_model(m33: f64) -> InternalModel {
    match InternalModel::nominal(TS, 0.1, 18.0, 5.0, m33, A1, B1) {
        Ok(m) => m,
        Err(e) => unreachable!("{e}"),
    }
}

fn ok<T>(r: Result<T, PfcError>) -> T {
    match r {
        Ok(v) => v,
        Err(e) => unreachable!("unexpected error: {e}"),
    }
}

/// Deterministic pseudo-random numbers in [-1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 11) as f64 / (1_u64 << 53) as f64) * 2.0 - 1.0
    }
    fn vec4(&mut self) -> Vector4<f64> {
        Vector4::new(self.next(), self.next(), self.next(), self.next())
    }
    fn vec2(&mut self) -> Vector2<f64> {
        Vector2::new(self.next(), self.next())
    }
}

fn models() -> [InternalModel; 4] {
    [
        reference_model(M33_SPADO),
        reference_model(M33_PLANT),
        InternalModel {
            a1: 20.0,
            den: 3.0,
            b3: -2e-3,
            b4: 0.7e-3,
            e3: 1e-3,
        },
        InternalModel {
            a1: -5.0,
            den: 12.0,
            b3: 5e-4,
            b4: 1.3e-3,
            e3: -2e-4,
        },
    ]
}

#[test]
fn cached_closed_forms_are_the_products_bit_for_bit() {
    // The powers of N, C N^r B and N^r e_2 are precomputed in closed
    // form; they must equal the plain products exactly (values, so
    // that a zero's sign does not matter).
    let c = output_matrix();
    let unit = Vector4::new(0.0, 0.0, 1.0, 0.0);
    for m in models() {
        let dm = ok(m.discretize(1e-3));
        let n = dm.n();
        assert_eq!(dm.n_pow[2], n * n);
        assert_eq!(dm.n_pow[3], n * n * n);
        for (r, nr) in dm.n_pow.iter().enumerate() {
            assert_eq!(dm.c_n_b[r], c * (nr * dm.b));
            assert_eq!(dm.n_unit[r], nr * unit);
        }
    }
    // Binomials against Pascal's triangle (exact in f64 here).
    let mut row = [0.0_f64; N_BINOMS];
    row[0] = 1.0;
    for n in 0..60 {
        assert_eq!(binoms(n), row, "n = {n}");
        for k in (1..N_BINOMS).rev() {
            row[k] += row[k - 1];
        }
    }
    let big = binoms(400);
    assert_eq!(big[2], 79_800.0);
    let c400_7: u128 = (394..=400).product::<u128>() / 5040;
    assert_eq!(big[7], c400_7 as f64);
}

fn rel_err<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> f64 {
    let scale = b.norm();
    if scale == 0.0 {
        a.norm()
    } else {
        (a - b).norm() / scale
    }
}

/// `f(dm, h, A^h)` for every model's discretization `dm` and `h` in
/// `0..=400`, `A^h` by repeated multiplication.
fn for_each_power(mut f: impl FnMut(&DiscreteModel, usize, &Matrix4<f64>)) {
    for model in models() {
        let dm = ok(model.discretize(TS));
        let mut power = Matrix4::identity();
        for h in 0..=400 {
            f(&dm, h, &power);
            power *= dm.a();
        }
    }
}

#[test]
fn a_pow_matches_repeated_multiplication() {
    for_each_power(|dm, h, direct| {
        let err = rel_err(&dm.a_pow(h), direct);
        assert!(err < 1e-12, "h = {h}: relative error {err}");
    });
    for model in models() {
        let dm = ok(model.discretize(TS));
        assert_eq!(dm.n() * dm.n() * dm.n() * dm.n(), Matrix4::zeros());
    }
}

/// (34) by loops, basis in ticks, A^{q-1} by repeated multiplication.
fn direct_forced(dm: &DiscreteModel, p: usize, i: usize) -> Vector2<f64> {
    let c = output_matrix();
    let a = dm.a();
    let mut aq = Matrix4::identity(); // A^{q-1}
    let mut out = Vector2::zeros();
    for q in 1..=i {
        let w = ((i - q) as f64).powi(p as i32); // 0^0 = 1
        out += c * (aq * dm.b()) * w;
        aq *= a;
    }
    out
}

#[test]
fn forced_response_matches_direct_sum() {
    for model in models() {
        let dm = ok(model.discretize(TS));
        for p in 0..MAX_NB {
            for i in [0, 1, 2, 3, 4, 7, 50, 67, 100, 133, 200, 400] {
                let closed = dm.forced_response(p, i).unwrap_or_default();
                let direct = direct_forced(&dm, p, i);
                let err = rel_err(&closed, &direct);
                assert!(
                    err < 1e-12,
                    "p = {p}, i = {i}: {closed} vs {direct} ({err})"
                );
            }
        }
        assert!(dm.forced_response(MAX_NB, 10).is_none());
    }
}

#[test]
fn affine_response_matches_direct_sum() {
    // sum_{q < h} A^q e, accumulated along h (from zero for each model).
    let mut direct = Vector4::zeros();
    for_each_power(|dm, h, power| {
        if h == 0 {
            direct = Vector4::zeros();
        }
        let err = rel_err(&dm.affine_response(h), &direct);
        assert!(err < 1e-12, "h = {h}: relative error {err}");
        direct += power * dm.e();
    });
}

#[test]
fn prediction_matches_forward_simulation() {
    let mut rng = Lcg(7);
    for model in models() {
        let dm = ok(model.discretize(TS));
        for affine in [false, true] {
            let x0 = rng.vec4();
            let mu = [
                rng.next(),
                rng.next() * 1e-2,
                rng.next() * 1e-4,
                rng.next() * 1e-6,
            ];
            let mut x = x0;
            for h in 0..=250_usize {
                let pred = dm.predict(&x0, &mu, h, affine);
                let sim = output_matrix() * x;
                let err = rel_err(&pred, &sim);
                assert!(err < 1e-11, "h = {h}: {pred} vs {sim} ({err})");
                let i = h as f64;
                let u = mu[0] + mu[1] * i + mu[2] * i * i + mu[3] * i * i * i;
                x = dm.a() * x + dm.b() * u + if affine { dm.e() } else { Vector4::zeros() };
            }
        }
    }
}

/// How the brute-force reference solves the least squares.
#[derive(Clone, Copy, Debug)]
enum Solve {
    /// `(G^T W^2 G)^-1 G^T W^2` with nalgebra's inverse.
    Normal,
    /// nalgebra's Householder QR of `W G`: `R^-1 Q^T W`.
    Qr,
}

/// The gains by brute force: explicit powers by repeated multiplication,
/// `G_F` by the loop sum (34), the pseudo-inverse by `solve`.
/// `time_basis` uses the paper's (34) scaling `((i-q) Ts)^p`.
fn direct_gains<const R: usize, const NB: usize>(
    design: &PfcDesign,
    model: &InternalModel,
    time_basis: bool,
    solve: Solve,
) -> (Vector4<f64>, [Vector2<f64>; MAX_NH], Vector2<f64>, f64, f64) {
    let dm = ok(model.discretize(design.ts));
    let h = ok(design.coincidence_points());
    let n_h = R / 2;
    let a = dm.a();
    let c = output_matrix();
    let w = design.output_weights;
    let mut gf = SMatrix::<f64, R, NB>::zeros();
    let mut wm = SMatrix::<f64, R, R>::zeros();
    for j in 0..n_h {
        let hj = h[j];
        for p in 0..NB {
            let mut aq = Matrix4::identity();
            let mut acc = Vector2::zeros();
            for q in 1..=hj {
                let base = (hj - q) as f64 * if time_basis { design.ts } else { 1.0 };
                acc += c * (aq * dm.b()) * base.powi(p as i32);
                aq *= a;
            }
            gf[(2 * j, p)] = acc[0];
            gf[(2 * j + 1, p)] = acc[1];
        }
        wm[(2 * j, 2 * j)] = w[0];
        wm[(2 * j + 1, 2 * j + 1)] = w[1];
    }
    // 1-norm condition number of the reference's linear solve.
    let mut cond = 1.0;
    let pinv: SMatrix<f64, NB, R> = match solve {
        Solve::Normal => {
            let w2 = wm * wm;
            let normal = gf.transpose() * w2 * gf;
            let inv = normal
                .try_inverse()
                .unwrap_or_else(SMatrix::<f64, NB, NB>::zeros);
            let n1 = |m: &SMatrix<f64, NB, NB>| {
                m.column_iter()
                    .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
                    .fold(0.0_f64, f64::max)
            };
            cond = n1(&normal) * n1(&inv);
            inv * gf.transpose() * w2
        }
        Solve::Qr => {
            // Modified Gram-Schmidt, twice (independent of the
            // Householder code under test).
            let a = wm * gf;
            let mut q = a;
            let mut r = SMatrix::<f64, NB, NB>::zeros();
            for k in 0..NB {
                for _pass in 0..2 {
                    for i in 0..k {
                        let qi = q.column(i).into_owned();
                        let d = qi.dot(&q.column(k));
                        r[(i, k)] += d;
                        let upd = q.column(k) - qi * d;
                        q.set_column(k, &upd);
                    }
                }
                let nrm = q.column(k).norm();
                r[(k, k)] = nrm;
                let upd = q.column(k) / nrm;
                q.set_column(k, &upd);
            }
            let rinv = r
                .try_inverse()
                .unwrap_or_else(SMatrix::<f64, NB, NB>::zeros);
            rinv * q.transpose() * wm
        }
    };
    let mut g = [Vector2::zeros(); MAX_NH];
    let mut kx = Vector4::zeros();
    let mut ky = Vector2::zeros();
    let mut u_aff = 0.0;
    let alpha = (-3.0 * design.ts / design.t_clrt).exp();
    for j in 0..n_h {
        g[j] = Vector2::new(pinv[(0, 2 * j)], pinv[(0, 2 * j + 1)]);
        let mut ah = Matrix4::identity();
        let mut free = Vector4::zeros();
        for _ in 0..h[j] {
            free += ah * dm.e();
            ah *= a;
        }
        kx -= (c * ah).transpose() * g[j];
        ky -= g[j] * alpha.powi(h[j] as i32);
        if design.affine {
            u_aff -= g[j].dot(&(c * free));
        }
    }
    (kx, g, ky, u_aff, cond)
}

/// Compare with the brute force; returns the largest relative deviation.
/// The normal equations square the condition number, so their tolerance
/// is `tol * condition`.
fn check_against_direct<const R: usize, const NB: usize>(
    design: &PfcDesign,
    model: &InternalModel,
    tol: f64,
) -> f64 {
    let gains = ok(PfcGains::compute(design, model));
    let mut worst = 0.0_f64;
    for (time_basis, solve) in [
        (false, Solve::Qr),
        (true, Solve::Qr),
        (false, Solve::Normal),
        (true, Solve::Normal),
    ] {
        let (kx, g, ky, u_aff, cond_normal) =
            direct_gains::<R, NB>(design, model, time_basis, solve);
        // The brute force itself is only as good as the conditioning
        // allows: its loop sums carry rounding through `condition`, and
        // the normal equations through the (squared) condition of their
        // unequilibrated normal matrix.
        let cond = gains.condition().max(1.0);
        if matches!(solve, Solve::Normal) && cond_normal > 1e9 {
            // The normal equations (with nalgebra's closed-form 4x4
            // inverse) lose too many digits here (condition up to 1e18
            // with the basis in ticks, n_B = 4); the QR brute force and
            // the exact rational reference cover these cases.
            continue;
        }
        let tol = match solve {
            Solve::Qr => tol.max(1e-15 * cond),
            Solve::Normal => tol.max(1e-15 * cond_normal),
        };
        let mut errs = [0.0_f64; 2 + MAX_NH + 1];
        errs[0] = rel_err(&gains.kx(), &kx);
        errs[1] = rel_err(&gains.ky(), &ky);
        // The g_j relative to the norm of the whole first row of G_F^+.
        let row_norm = math::sqrt(g.iter().map(|v| v.norm_squared()).sum::<f64>());
        for (j, gj) in gains.g().iter().enumerate() {
            errs[2 + j] = (gj - g[j]).norm() / row_norm;
        }
        errs[2 + MAX_NH] = if u_aff == 0.0 {
            abs(gains.u_aff())
        } else {
            abs(gains.u_aff() - u_aff) / abs(u_aff)
        };
        let e = errs.iter().fold(0.0_f64, |a, &b| a.max(b));
        assert!(
            e < tol,
            "{design:?} {model:?} basis-in-time {time_basis} {solve:?}: {errs:?}\n\
             kx {} vs {kx}",
            gains.kx()
        );
        if matches!(solve, Solve::Qr) {
            worst = worst.max(e);
        }
    }
    worst
}

#[test]
fn gains_match_direct_computation() {
    // Each design with its checker, instantiated for the design's stacked
    // output count (2 n_h) and basis count (n_B).
    type Check = fn(&PfcDesign, &InternalModel, f64) -> f64;
    let base = PfcDesign::default();
    let design = |n_h: usize, n_b: usize| PfcDesign { n_h, n_b, ..base };
    let weighted = PfcDesign {
        output_weights: [2.0, 0.5],
        ..base
    };
    let floor = PfcDesign {
        t_clrt: 0.4,
        rounding: CoincidenceRounding::Floor,
        ..design(3, 2)
    };
    let cases: [(PfcDesign, Check); 7] = [
        (base, check_against_direct::<4, 3>),
        (weighted, check_against_direct::<4, 3>),
        (PfcDesign::paper(), check_against_direct::<6, 3>),
        (design(1, 2), check_against_direct::<2, 2>),
        (design(1, 1), check_against_direct::<2, 1>),
        (floor, check_against_direct::<6, 2>),
        (design(2, 4), check_against_direct::<4, 4>),
    ];
    let tol = 1e-12;
    let mut worst = 0.0_f64;
    for model in models() {
        for (d, check) in &cases {
            worst = worst.max(check(d, &model, tol));
        }
    }
    std::println!("largest relative deviation from the QR brute force: {worst:.3e}");
}

/// Reference values from exact rational arithmetic (Python `fractions`,
/// `G_F` by the loop sum (34), normal equations solved exactly) for the
/// reference robot with `B_3 = -Ts 3.265 / 6.8`. The inputs here are
/// rounded to `f64`, which the conditioning amplifies to about `1e-12`.
#[test]
fn gains_match_exact_rational_reference() {
    let model = reference_model(M33_PLANT);
    let cases: [(PfcDesign, &[f64], [f64; 4]); 3] = [
        (
            PfcDesign::default(),
            &[
                113205.30520847412,
                53596.40920916315,
                3306.545719389624,
                1588.1916402275012,
            ],
            [
                -116511.85092786375,
                -59701.28729576155,
                -11981.839664725338,
                -5840.645431425459,
            ],
        ),
        (
            PfcDesign::paper(),
            &[
                -771.4436406269892,
                1627.6368120275818,
                330.766165168514,
                -625.7888958869544,
                -48.01476296229045,
                1.2390850202668977,
            ],
            [
                488.69223842076565,
                -995.7016353164041,
                28.213059997614963,
                -46.3849352336169,
            ],
        ),
        (
            PfcDesign {
                n_b: 4,
                ..PfcDesign::default()
            },
            &[
                113205.30520847412,
                52580.93691332625,
                16705.900425099615,
                7960.275151537542,
            ],
            [
                -129911.20563357374,
                -66981.2872070391,
                -14661.710605867336,
                -7140.458558026869,
            ],
        ),
    ];
    for (design, g_exact, kx_exact) in cases {
        let gains = ok(PfcGains::compute(&design, &model));
        let mut diff = 0.0;
        let mut norm = 0.0;
        for (gj, pair) in gains.g().iter().zip(g_exact.chunks(2)) {
            let e = Vector2::new(pair[0], pair[1]);
            diff += (gj - e).norm_squared();
            norm += e.norm_squared();
        }
        let eg = math::sqrt(diff / norm);
        let ek = rel_err(&gains.kx(), &Vector4::from(kx_exact));
        std::println!("{design:?}: rel. error g {eg:.2e}, kx {ek:.2e}");
        assert!(eg < 2e-12 && ek < 2e-12, "g {eg:e}, kx {ek:e}");
    }
}

/// A target in the span of `G_F` is reproduced exactly: choose `mu`, make
/// the future command so that `y_R[k+h_j]` equals the prediction with that
/// `mu`, and the law returns `mu_0`.
#[test]
fn consistent_target_is_reproduced() {
    let mut rng = Lcg(11);
    for model in models() {
        let dm = ok(model.discretize(TS));
        for design in [
            PfcDesign::default(),
            PfcDesign {
                n_b: 4,
                ..PfcDesign::default()
            },
            PfcDesign {
                n_h: 3,
                ..PfcDesign::default()
            },
            PfcDesign {
                n_h: 4,
                n_b: 4,
                output_weights: [3.0, 0.2],
                ..PfcDesign::default()
            },
        ] {
            let gains = ok(PfcGains::compute(&design, &model));
            let mut mu = [0.0; MAX_NB];
            let scales = [1.0, 1e-2, 1e-4, 1e-6];
            for p in 0..design.n_b {
                mu[p] = rng.next() * scales[p];
            }
            let x = rng.vec4();
            let y_p = rng.vec2();
            let s_now = rng.vec2();
            let mut s_future = [Vector2::zeros(); MAX_NH];
            for (j, &hj) in gains.coincidence_points().iter().enumerate() {
                let y_r = dm.predict(&x, &mu, hj, design.affine);
                s_future[j] = y_r + (s_now - y_p) * gains.alpha_h()[j];
            }
            let u = gains.control(&x, &y_p, &s_now, &s_future);
            // Scale of the terms that cancel in the dot products.
            let mut scale = gains.kx().norm() * x.norm()
                + gains.ky().norm() * (s_now - y_p).norm()
                + abs(gains.u_aff());
            for (gj, sj) in gains.g().iter().zip(s_future.iter()) {
                scale += gj.norm() * sj.norm();
            }
            assert!(
                abs(u - mu[0]) < 1e-13 * scale,
                "{u} vs {} (scale {scale:.3e})",
                mu[0]
            );
        }
    }
}

#[test]
fn printed_form_32_is_equivalent() {
    let mut rng = Lcg(3);
    let model = reference_model(M33_PLANT);
    let dm = ok(model.discretize(TS));
    let c = output_matrix();
    for design in [PfcDesign::paper(), PfcDesign::default()] {
        let design = PfcDesign {
            affine: false,
            ..design
        };
        let gains = ok(PfcGains::compute(&design, &model));
        for _ in 0..10 {
            let x = rng.vec4();
            let y_p = c * x;
            let s = rng.vec2();
            let mut printed = 0.0;
            for (j, &hj) in gains.coincidence_points().iter().enumerate() {
                let t = (s - y_p) * (1.0 - gains.alpha_h()[j])
                    + c * ((Matrix4::identity() - dm.a_pow(hj)) * x);
                printed += gains.g()[j].dot(&t);
            }
            let u = gains.control(&x, &y_p, &s, &[s; MAX_NH]);
            let u2 = gains.control_constant(&x, &y_p, &s);
            assert!(
                abs(u - printed) <= 1e-9 * abs(printed).max(1.0),
                "{u} vs {printed}"
            );
            assert!(abs(u - u2) <= 1e-12 * abs(u).max(1.0));
        }
    }
}

#[test]
fn preview_off_ignores_future_command() {
    let model = reference_model(M33_PLANT);
    let gains = ok(PfcGains::compute(&PfcDesign::paper(), &model));
    let x = Vector4::new(0.1, -0.2, 0.3, -0.4);
    let y_p = Vector2::new(0.1, -0.2);
    let s = Vector2::new(1.0, 0.0);
    let u1 = gains.control(&x, &y_p, &s, &[s; MAX_NH]);
    let u2 = gains.control(&x, &y_p, &s, &[Vector2::new(5.0, 1.0); MAX_NH]);
    assert_eq!(u1, u2);
    assert!(!gains.preview());
    assert_eq!(gains.u_aff(), 0.0);
}

#[test]
fn set_e3_matches_recompute() {
    let model = reference_model(M33_PLANT);
    let design = PfcDesign::default();
    let mut gains = ok(PfcGains::compute(&design, &model));
    let other = InternalModel {
        e3: 3.0 * model.e3 + 1e-4,
        ..model
    };
    ok(gains.set_e3(other.e3));
    let fresh = ok(PfcGains::compute(&design, &other));
    assert!(abs(gains.u_aff() - fresh.u_aff()) <= 1e-12 * abs(fresh.u_aff()));
    assert!(gains.set_e3(f64::NAN).is_err());
    assert!(fresh.u_aff() != 0.0);
}

#[test]
fn coincidence_points_and_rounding() {
    let mut d = PfcDesign::paper();
    assert_eq!(ok(d.coincidence_points())[..3], [67, 100, 200]);
    d.rounding = CoincidenceRounding::Floor;
    assert_eq!(ok(d.coincidence_points())[..3], [66, 100, 200]);
    d.rounding = CoincidenceRounding::Ceil;
    assert_eq!(ok(d.coincidence_points())[..3], [67, 100, 200]);
    // 0.3 / 1e-3 = 299.99999999999994 in floating point: floors to 300.
    d.t_clrt = 0.3;
    d.rounding = CoincidenceRounding::Floor;
    assert_eq!(ok(d.coincidence_points())[..3], [100, 150, 300]);
    assert_eq!(
        ok(PfcDesign::default().coincidence_points())[..2],
        [100, 200]
    );
    let d8 = PfcDesign {
        n_h: 8,
        ..PfcDesign::default()
    };
    assert_eq!(
        ok(d8.coincidence_points()),
        [25, 29, 33, 40, 50, 67, 100, 200]
    );
}

#[test]
fn error_cases() {
    use PfcError::{CoincidenceTooLong, CoincidenceTooShort, SingularGf};
    let model = reference_model(M33_PLANT);
    let base = PfcDesign::default();
    let design = |t_clrt: f64, n_h: usize, n_b: usize| PfcDesign {
        t_clrt,
        n_h,
        n_b,
        ..base
    };
    // No input effect at all.
    let dead = InternalModel {
        b3: 0.0,
        b4: 0.0,
        ..model
    };
    let (t, h, b) = (base.t_clrt, base.n_h, base.n_b);
    // (design, model, the expected error)
    type Case<'a> = (PfcDesign, &'a InternalModel, fn(&PfcError) -> bool);
    let cases: [Case; 5] = [
        // Too short: 2 ms for 3 points -> 0.67, 1, 2 ticks -> 1, 1, 2.
        (design(2e-3, 3, b), &model, |e| {
            matches!(
                e,
                CoincidenceTooShort {
                    j: 2,
                    h: 1,
                    n_h: 3,
                    ..
                }
            )
        }),
        (design(0.4e-3, 1, 1), &model, |e| {
            matches!(e, CoincidenceTooShort { j: 1, h: 0, .. })
        }),
        (design(1e4, h, b), &model, |e| {
            matches!(e, CoincidenceTooLong { .. })
        }),
        // n_B > 2 n_h.
        (design(t, 1, 3), &model, |e| {
            matches!(e, SingularGf { n_b: 3, n_h: 1, .. })
        }),
        (base, &dead, |e| matches!(e, SingularGf { .. })),
    ];
    for (d, m, expected) in cases {
        let e = PfcGains::compute(&d, m).err();
        assert!(e.as_ref().is_some_and(expected), "{d:?}: {e:?}");
    }
    // Non-finite and out-of-range design fields.
    let bad = [
        PfcDesign {
            ts: f64::NAN,
            ..base
        },
        PfcDesign { ts: 0.0, ..base },
        PfcDesign {
            ts: f64::INFINITY,
            ..base
        },
        PfcDesign {
            t_clrt: f64::NAN,
            ..base
        },
        PfcDesign {
            t_clrt: -0.2,
            ..base
        },
        PfcDesign { n_h: 0, ..base },
        PfcDesign {
            n_h: MAX_NH + 1,
            ..base
        },
        PfcDesign { n_b: 0, ..base },
        PfcDesign {
            n_b: MAX_NB + 1,
            ..base
        },
        PfcDesign {
            output_weights: [f64::NAN, 1.0],
            ..base
        },
        PfcDesign {
            output_weights: [1.0, 0.0],
            ..base
        },
    ];
    for d in bad {
        assert!(
            matches!(
                PfcGains::compute(&d, &model),
                Err(PfcError::InvalidDesign { .. })
            ),
            "{d:?}"
        );
    }
    for m in [
        InternalModel {
            a1: f64::NAN,
            ..model
        },
        InternalModel { den: 0.0, ..model },
        InternalModel {
            b3: f64::INFINITY,
            ..model
        },
        InternalModel {
            e3: f64::NAN,
            ..model
        },
    ] {
        assert!(
            matches!(
                PfcGains::compute(&base, &m),
                Err(PfcError::InvalidModel { .. })
            ),
            "{m:?}"
        );
    }
    assert!(InternalModel::nominal(TS, 0.1, 18.0, -1.8, 3.0, A1, B1).is_err());
    assert!(InternalModel::nominal(f64::NAN, 0.1, 18.0, 5.0, 3.0, A1, B1).is_err());
}

#[test]
fn nominal_model_signs() {
    let m = reference_model(M33_SPADO);
    assert!(abs(m.den - DEN) < 1e-12);
    assert!(abs(m.b3 + TS * M33_SPADO / DEN) < 1e-18);
    assert_eq!(m.b4, TS);
    // docs/model.md section 2 item 1: E_3 = -Ts b1 / den > 0 for b1 < 0.
    assert!(abs(m.e3 - TS * 15.70 / DEN) < 1e-18);
    // The balanced lean theta_p = b1 / a1 is an equilibrium of the model.
    let dm = ok(m.discretize(TS));
    let x = Vector4::new(0.0, B1 / A1, 0.0, 0.0);
    let x1 = dm.a() * x + dm.e();
    assert!((x1 - x).norm() < 1e-15);
}

/// Closed-loop report (not a stability assertion for the paper design):
/// spectral radius of `A + B k_eff^T` for the reference numbers.
#[test]
fn closed_loop_report() {
    let plant_b3 = -TS * M33_PLANT / DEN;
    for (label, m33) in [
        ("SPADO m_n33 = 2.765", M33_SPADO),
        ("plant m33 + R_w m13 = 3.265", M33_PLANT),
    ] {
        let model = reference_model(m33);
        let dm = ok(model.discretize(TS));
        let mut plant_b = dm.b();
        plant_b[2] = plant_b3;
        for (name, design) in [
            ("paper n_h = 3", PfcDesign::paper()),
            ("n_h = 2", PfcDesign::default()),
            (
                "n_h = 1",
                PfcDesign {
                    n_h: 1,
                    n_b: 2,
                    ..PfcDesign::default()
                },
            ),
            (
                "n_h = 2, T_CLRT = 0.4",
                PfcDesign {
                    t_clrt: 0.4,
                    ..PfcDesign::default()
                },
            ),
        ] {
            let gains = ok(PfcGains::compute(&design, &model));
            let own = gains.closed_loop_matrix(&dm.a(), &dm.b());
            let vs_plant = gains.closed_loop_matrix(&dm.a(), &plant_b);
            let mags_own = eigenvalue_magnitudes(&own).unwrap_or([f64::NAN; 4]);
            let mags_plant = eigenvalue_magnitudes(&vs_plant).unwrap_or([f64::NAN; 4]);
            std::println!(
                "{label:28} {name:22} h = {:?} cond = {:.3e}\n    \
                 model loop |lambda| = {:?}\n    \
                 plant(B3 = 3.265) loop |lambda| = {:?}\n    \
                 kx = {:?} ky = {:?}\n    g = {:?}",
                gains.coincidence_points(),
                gains.condition(),
                mags_own,
                mags_plant,
                gains.kx().as_slice(),
                gains.ky().as_slice(),
                gains
                    .g()
                    .iter()
                    .map(|v| [v[0], v[1]])
                    .collect::<std::vec::Vec<_>>()
            );
            assert!(mags_own.iter().all(|v| v.is_finite()));
        }
    }
    // The working default with the matched B_3 is stable.
    let model = reference_model(M33_PLANT);
    let dm = ok(model.discretize(TS));
    let gains = ok(PfcGains::compute(&PfcDesign::default(), &model));
    let rho = spectral_radius(&gains.closed_loop_matrix(&dm.a(), &dm.b())).unwrap_or(f64::NAN);
    assert!(rho < 1.0, "{rho}");
}
