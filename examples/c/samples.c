/*
 * A sampled command through twmr's C API, without a heap: the paper's motion
 * (the trapezoid (50) after a 1 s hold, to 75 m) given as 22 waypoints, one
 * per second, with a yaw turn to 0.4 rad from 7 s to 11 s, interpolated by a
 * cubic spline. The firmware's own fixed-capacity array holds the fitted
 * knots (`twmr_samples_fit`), and the controller reads them from there at
 * every tick. The robot and the loop are those of paper.c (example.h): a
 * 3 kg load the controller's model does not know, 21 s at 1 kHz, RK4 at four
 * substeps per tick. The same run as Python's
 *     twmr.simulate(Scenario(command=Samples(t, d, interpolation="spline",
 *                                            phi=phi), ...), controller)
 * and its torques are bit-identical to it (tests/test_c_example.py).
 *
 * Usage: samples [KIND [TORQUES_FILE|- [OPTION=VALUE ...]]], as paper.c's
 * (example.h).
 */
#include <math.h>
#include <stdio.h>

#include "example.h"

#define N_SAMPLES 22
/* The firmware's capacity: more knots than this command needs. */
#define KNOT_CAPACITY 64

/* The knots live as long as the controller follows them. */
static TwmrKnot knots[KNOT_CAPACITY];

/* The paper's position (50) after a 1 s hold, at t (s). */
static double paper_position(double t) {
    double tau = t - 1.0, s;
    if (tau <= 0.0) return 0.0;
    if (tau <= 5.0) return 0.75 * tau * tau;
    if (tau <= 10.0) return 18.75 + 7.5 * (tau - 5.0);
    if (tau <= 15.0) {
        s = tau - 10.0;
        return 56.25 + 7.5 * s - 0.75 * s * s;
    }
    return 75.0;
}

int main(int argc, char **argv) {
    Example e;
    TwmrCommand command;
    double t_s[N_SAMPLES], d_s[N_SAMPLES], phi_s[N_SAMPLES];
    double sq = 0.0, max_err = 0.0, err = 0.0, max_yaw = 0.0;
    long k;
    int i, fallen = 0, rc;

    /* The waypoints, then the fit into the firmware's knot array. */
    for (i = 0; i < N_SAMPLES; ++i) {
        t_s[i] = (double)i;
        d_s[i] = paper_position(t_s[i]);
        phi_s[i] = (i >= 7 && i <= 11) ? 0.4 : 0.0;
    }
    if (example_check(twmr_samples_fit(t_s, d_s, phi_s, N_SAMPLES, TWMR_INTERPOLATION_SPLINE,
                                       knots, KNOT_CAPACITY),
                      "fit"))
        return 1;
    if (example_check(twmr_command_samples(knots, N_SAMPLES, &command), "command")) return 1;
    if ((rc = example_start(&e, argc, argv, &command)) != 0) return rc;

    for (k = 0; k < e.n_ticks; ++k) {
        if (example_tick(&e, k)) return 1;
        err = e.x[0] - e.info.d_cmd;
        sq += err * err;
        if (fabs(err) > max_err) max_err = fabs(err);
        if (fabs(e.x[1]) > max_yaw) max_yaw = fabs(e.x[1]);
        if (example_advance(&e, &fallen)) return 1;
        if (fallen) {
            ++k;
            break;
        }
    }

    printf("controller            %s\n", e.name);
    printf("samples               %d (%d knots of %d bytes)\n", N_SAMPLES, KNOT_CAPACITY,
           (int)sizeof knots[0]);
    printf("ticks                 %ld\n", k);
    printf("rms_position_error    %.6f m\n", sqrt(sq / (double)k));
    printf("max_position_error    %.6f m\n", max_err);
    printf("final_position_error  %.6f m\n", fabs(err));
    printf("max_abs_yaw           %.6f rad\n", max_yaw);
    printf("fallen                %d\n", fallen);

    if (example_finish(&e)) return 1;
    return fallen;
}
