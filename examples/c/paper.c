/*
 * The paper scenario (IV-B) in closed loop through twmr's C API: the robot
 * carries a 3 kg load that the controller's model does not know (the
 * observers find it), balanced at rest; after a 1 s hold it follows the
 * trapezoid (50) to 75 m; 21 s at 1 kHz, the plant integrated by RK4 at four
 * substeps per tick. The same run as Python's
 *     twmr.simulate(twmr.presets.paper(), twmr.PfcController())
 * and its torques are bit-identical to it (tests/test_c_example.py).
 *
 * Usage: paper [KIND [TORQUES_FILE|- [OPTION=VALUE ...]]]
 * (example.h): KIND pfc (default), cascade, lqr or mpc; TORQUES_FILE
 * receives the torques of every tick as raw native doubles, [tau_r, tau_l,
 * tau_a] per tick; options by their Python names, e.g.
 *     paper pfc tau.bin preset=ideal t_clrt=0.5
 * is twmr.simulate(twmr.presets.paper(),
 *                  twmr.PfcController(preset="ideal", t_clrt=0.5)).
 *
 * No heap: the controller and the plant live in static storage; the loop's
 * set-up and steps are example.h's, shared with samples.c.
 * Build: see the README's "On the robot".
 */
#include <math.h>
#include <stdio.h>

#include "example.h"

int main(int argc, char **argv) {
    Example e;
    TwmrCommand command;
    TwmrControllerStatus status;
    const double pi = 2.0 * TWMR_ARM_HORIZONTAL;
    double sq = 0.0, max_err = 0.0, err = 0.0, f_limit;
    double pitch_min = 1e300, pitch_max = -1e300, max_tau = 0.0;
    long k, saturated = 0;
    int fallen = 0, rc;

    if (example_check(twmr_command_paper(1.0, &command), "command")) return 1;
    if ((rc = example_start(&e, argc, argv, &command)) != 0) return rc;
    /* eq. (37): the translational force the wheel motors can give. */
    f_limit = 2.0 * e.robot.wheel_gear_ratio * e.robot.wheel_torque_limit / e.robot.wheel_radius;

    for (k = 0; k < e.n_ticks; ++k) {
        if (example_tick(&e, k)) return 1;
        /* Metrics on the state at the start of the tick, as twmr.SimResult. */
        err = e.x[0] - e.info.d_cmd;
        sq += err * err;
        if (fabs(err) > max_err) max_err = fabs(err);
        if (e.x[2] < pitch_min) pitch_min = e.x[2];
        if (e.x[2] > pitch_max) pitch_max = e.x[2];
        if (fabs(e.tau[0]) > max_tau) max_tau = fabs(e.tau[0]);
        if (fabs(e.tau[1]) > max_tau) max_tau = fabs(e.tau[1]);
        if (fabs(e.info.f_d) >= f_limit * (1.0 - 1e-9)) ++saturated;
        if (example_advance(&e, &fallen)) return 1;
        if (fallen) {
            ++k;
            break;
        }
    }
    if (example_check(twmr_controller_status(e.controller, &status), "status")) return 1;

    printf("controller            %s\n", e.name);
    printf("ticks                 %ld\n", k);
    printf("rms_position_error    %.6f m\n", sqrt(sq / (double)k));
    printf("max_position_error    %.6f m\n", max_err);
    printf("final_position_error  %.6f m\n", fabs(err));
    printf("pitch_min_deg         %.3f\n", pitch_min * 180.0 / pi);
    printf("pitch_max_deg         %.3f\n", pitch_max * 180.0 / pi);
    printf("max_abs_wheel_torque  %.6f N m\n", max_tau);
    printf("saturation_fraction   %.6f\n", (double)saturated / (double)k);
    printf("load_estimate         %.6f kg\n", e.info.load_mass);
    printf("fallen                %d\n", fallen);
    printf("faults                %d %d %d\n", status.bad_measurement, status.numerical_fault,
           status.model_update_failed);

    if (example_finish(&e)) return 1;
    return fallen;
}
