//! Integration tests of the PFC precomputation through the public API
//! (`twmr_core::pfc`): the reference robot of docs/model.md, section 4.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::{Vector2, Vector4};
use twmr_core::pfc::{
    eigenvalue_magnitudes, output_matrix, spectral_radius, InternalModel, PfcDesign, PfcError,
    PfcGains, MAX_NH,
};

const TS: f64 = 1e-3;
const A1: f64 = 49.05;
const B1: f64 = -15.70;
/// The plant's `m33 + R_w m13` (docs/model.md section 3: B_3 must match the plant).
const M33_PLANT: f64 = 3.265;

fn reference_model() -> Result<InternalModel, PfcError> {
    InternalModel::nominal(TS, 0.1, 18.0, 5.0, M33_PLANT, A1, B1)
}

/// Run the realigned internal model (`y_P = C x`) under the law for `ticks`
/// steps with the command `s(k)`; returns the final state.
fn simulate(
    gains: &PfcGains,
    model: &InternalModel,
    x0: Vector4<f64>,
    ticks: usize,
    s: impl Fn(usize) -> Vector2<f64>,
) -> Result<Vector4<f64>, PfcError> {
    let dm = model.discretize(TS)?;
    let c = output_matrix();
    let mut x = x0;
    for k in 0..ticks {
        let mut s_future = [Vector2::zeros(); MAX_NH];
        for (slot, &h) in s_future.iter_mut().zip(gains.coincidence_points()) {
            *slot = s(k + h);
        }
        let u = gains.control(&x, &(c * x), &s(k), &s_future);
        x = dm.a() * x + dm.b() * u + dm.e();
    }
    Ok(x)
}

#[test]
fn default_design_settles_a_position_step() -> Result<(), PfcError> {
    let model = reference_model()?;
    let gains = PfcGains::compute(&PfcDesign::default(), &model)?;
    assert_eq!(gains.coincidence_points(), &[100, 200]);
    let lean = B1 / A1; // the model's balanced lean (docs/model.md section 2 item 1)
    let x0 = Vector4::new(0.0, lean, 0.0, 0.0);
    // Step of 0.5 m at k = 0, pitch command at the balanced lean.
    let x = simulate(&gains, &model, x0, 8000, |_| Vector2::new(0.5, lean))?;
    assert!((x[0] - 0.5).abs() < 1e-3, "d = {}", x[0]);
    assert!((x[1] - lean).abs() < 1e-3, "theta_p = {}", x[1]);
    assert!(x[2].abs() < 1e-3 && x[3].abs() < 1e-3, "{x}");
    Ok(())
}

#[test]
fn balanced_lean_is_an_equilibrium_of_the_law() -> Result<(), PfcError> {
    // With the affine term, holding the balanced posture needs no input.
    let model = reference_model()?;
    let gains = PfcGains::compute(&PfcDesign::default(), &model)?;
    let lean = B1 / A1;
    let x = Vector4::new(0.3, lean, 0.0, 0.0);
    let s = Vector2::new(0.3, lean);
    let u = gains.control_constant(&x, &(output_matrix() * x), &s);
    let scale = gains.kx().norm() * x.norm();
    assert!(u.abs() < 1e-12 * scale, "u = {u}");
    Ok(())
}

#[test]
fn closed_loop_radii_of_reference_designs() -> Result<(), PfcError> {
    let model = reference_model()?;
    let dm = model.discretize(TS)?;
    let rho = |d: &PfcDesign| -> Result<f64, PfcError> {
        let g = PfcGains::compute(d, &model)?;
        Ok(spectral_radius(&g.closed_loop_matrix(&dm.a(), &dm.b())).unwrap_or(f64::NAN))
    };
    let paper = rho(&PfcDesign::paper())?;
    let default = rho(&PfcDesign::default())?;
    println!("spectral radius: paper (n_h = 3) {paper:.6}, default (n_h = 2) {default:.6}");
    // docs/model.md section 3: about 1.0017 and 0.985.
    assert!((paper - 1.0017).abs() < 1e-4, "{paper}");
    assert!((default - 0.985).abs() < 1e-3, "{default}");
    let g = PfcGains::compute(&PfcDesign::default(), &model)?;
    let mags = eigenvalue_magnitudes(&g.closed_loop_matrix(&dm.a(), &dm.b()));
    assert!(mags.is_some_and(|m| m.iter().all(|v| *v < 1.0)));
    Ok(())
}

/// The design's `t_clrt` refused.
fn t_clrt_refused(e: &PfcError) -> bool {
    matches!(
        e,
        PfcError::InvalidDesign {
            field: "t_clrt",
            ..
        }
    )
}

#[test]
fn invalid_inputs_are_errors() -> Result<(), PfcError> {
    use PfcError::{CoincidenceTooShort, SingularGf};
    let model = reference_model()?;
    // The default design with `edit` applied.
    let with = |edit: fn(&mut PfcDesign)| {
        let mut d = PfcDesign::default();
        edit(&mut d);
        d
    };
    // (design, the expected error)
    type Case = (PfcDesign, fn(&PfcError) -> bool);
    let cases: [Case; 3] = [
        // n_B > 2 n_h: too many basis functions.
        (with(|d| (d.n_h, d.n_b) = (1, 3)), |e| {
            matches!(e, SingularGf { .. })
        }),
        (with(|d| d.t_clrt = f64::NAN), t_clrt_refused),
        (with(|d| (d.t_clrt, d.n_h) = (2e-3, 3)), |e| {
            matches!(e, CoincidenceTooShort { .. })
        }),
    ];
    for (d, expected) in cases {
        let e = PfcGains::compute(&d, &model).err();
        assert!(e.as_ref().is_some_and(expected), "{d:?}: {e:?}");
    }
    Ok(())
}
