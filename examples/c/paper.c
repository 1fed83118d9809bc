/*
 * The paper scenario (IV-B) in closed loop through twmr's C API: the robot
 * carries a 3 kg load that the controller's model does not know (the
 * observers find it), balanced at rest; after a 1 s hold it follows the
 * trapezoid (50) to 75 m; 21 s at 1 kHz, the plant integrated by RK4 at four
 * substeps per tick. The same run as Python's
 *     twmr.simulate(twmr.presets.paper(), twmr.PfcController())
 * and its torques are bit-identical to it (tests/test_c_example.py).
 *
 * Usage: paper [pfc|cascade|lqr [TORQUES_FILE]]
 * TORQUES_FILE receives the torques of every tick as raw native doubles,
 * [tau_r, tau_l, tau_a] per tick.
 *
 * No heap: the controller and the plant live in static storage.
 * Build: see examples/c/README.md (or the README's "On the robot").
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "twmr.h"

/* C99 storage aligned for a double (TWMR_STORAGE_ALIGN is 8). */
static union {
    double align;
    unsigned char bytes[TWMR_CONTROLLER_STORAGE_SIZE];
} controller_storage;
static union {
    double align;
    unsigned char bytes[TWMR_PLANT_STORAGE_SIZE];
} plant_storage;

/* Clamp to [-lim, lim], NaN to 0: the true robot's motors. */
static double clamp(double x, double lim) {
    if (x != x) return 0.0;
    return x > lim ? lim : (x < -lim ? -lim : x);
}

static int check(TwmrStatus s, const char *what) {
    if (s != TWMR_STATUS_OK) {
        fprintf(stderr, "%s: %s\n", what, twmr_status_message(s));
        return 1;
    }
    return 0;
}

int main(int argc, char **argv) {
    TwmrControllerOptions options;
    TwmrRobotParams robot, model;
    TwmrController *controller = NULL;
    TwmrPlant *plant = NULL;
    TwmrCommand command;
    TwmrTickInfo info;
    TwmrControllerStatus status;
    double x[8], tau[3], tau_hold[3];
    const double pi = 2.0 * TWMR_ARM_HORIZONTAL;
    const double fall_angle = 75.0 * pi / 180.0;
    FILE *out = NULL;
    double ts, dt, sq = 0.0, max_err = 0.0, err = 0.0, f_limit;
    double pitch_min = 1e300, pitch_max = -1e300, max_tau = 0.0;
    long k, n_ticks, saturated = 0;
    int sub, fallen = 0;

    if (check(twmr_controller_options_default(&options), "options")) return 1;
    if (argc > 1) {
        if (strcmp(argv[1], "pfc") == 0) options.kind = TWMR_CONTROLLER_KIND_PFC;
        else if (strcmp(argv[1], "cascade") == 0) options.kind = TWMR_CONTROLLER_KIND_CASCADE;
        else if (strcmp(argv[1], "lqr") == 0) options.kind = TWMR_CONTROLLER_KIND_LQR;
        else {
            fprintf(stderr, "usage: %s [pfc|cascade|lqr [TORQUES_FILE]]\n", argv[0]);
            return 2;
        }
    }
    if (argc > 2 && (out = fopen(argv[2], "wb")) == NULL) {
        perror(argv[2]);
        return 1;
    }

    /* The real robot carries the 3 kg load (the default parameters); the
     * controller believes there is none. */
    if (check(twmr_robot_params_default(&robot), "params")) return 1;
    model = robot;
    model.load_mass = 0.0;

    if (check(twmr_plant_init(&plant_storage, sizeof plant_storage, &robot, &plant), "plant"))
        return 1;
    if (check(twmr_controller_init(&controller_storage, sizeof controller_storage, &model,
                                   &options, &controller),
              "controller"))
        return 1;
    /* Balanced at rest with the arm horizontal. */
    if (check(twmr_plant_equilibrium(plant, TWMR_ARM_HORIZONTAL, x, tau_hold), "equilibrium"))
        return 1;
    if (check(twmr_command_paper(1.0, &command), "command")) return 1;
    if (check(twmr_controller_reset(controller, &command, x), "reset")) return 1;

    ts = twmr_controller_ts(controller);
    dt = ts / 4.0;
    n_ticks = lround(21.0 / ts);
    /* eq. (37): the translational force the wheel motors can give. */
    f_limit = 2.0 * robot.wheel_gear_ratio * robot.wheel_torque_limit / robot.wheel_radius;

    for (k = 0; k < n_ticks; ++k) {
        double t = (double)k * ts;
        if (check(twmr_controller_tick(controller, t, x, tau), "tick")) return 1;
        /* The real robot's motors deliver at most its limits (the controller
         * already keeps to its model's, which are the same here). */
        tau[0] = clamp(tau[0], robot.wheel_torque_limit);
        tau[1] = clamp(tau[1], robot.wheel_torque_limit);
        tau[2] = clamp(tau[2], robot.arm_torque_limit);
        if (check(twmr_controller_info(controller, &info), "info")) return 1;
        if (out != NULL && fwrite(tau, sizeof tau[0], 3, out) != 3) {
            perror("write");
            return 1;
        }
        /* Metrics on the state at the start of the tick, as twmr.SimResult. */
        err = x[0] - info.d_cmd;
        sq += err * err;
        if (fabs(err) > max_err) max_err = fabs(err);
        if (x[2] < pitch_min) pitch_min = x[2];
        if (x[2] > pitch_max) pitch_max = x[2];
        if (fabs(tau[0]) > max_tau) max_tau = fabs(tau[0]);
        if (fabs(tau[1]) > max_tau) max_tau = fabs(tau[1]);
        if (fabs(info.f_d) >= f_limit * (1.0 - 1e-9)) ++saturated;
        for (sub = 0; sub < 4; ++sub) {
            if (check(twmr_plant_step(plant, x, tau, 0.0, 0.0, dt, TWMR_INTEGRATOR_RK4, x),
                      "plant step"))
                return 1;
        }
        if (isnan(x[2]) || fabs(x[2]) > fall_angle) {
            fallen = 1;
            ++k;
            break;
        }
    }
    if (check(twmr_controller_status(controller, &status), "status")) return 1;

    printf("controller            %s\n", argc > 1 ? argv[1] : "pfc");
    printf("ticks                 %ld\n", k);
    printf("rms_position_error    %.6f m\n", sqrt(sq / (double)k));
    printf("max_position_error    %.6f m\n", max_err);
    printf("final_position_error  %.6f m\n", fabs(err));
    printf("pitch_min_deg         %.3f\n", pitch_min * 180.0 / pi);
    printf("pitch_max_deg         %.3f\n", pitch_max * 180.0 / pi);
    printf("max_abs_wheel_torque  %.6f N m\n", max_tau);
    printf("saturation_fraction   %.6f\n", (double)saturated / (double)k);
    printf("load_estimate         %.6f kg\n", info.load_mass);
    printf("fallen                %d\n", fallen);
    printf("faults                %d %d %d\n", status.bad_measurement, status.numerical_fault,
           status.model_update_failed);

    twmr_controller_drop(controller);
    twmr_plant_drop(plant);
    if (out != NULL && fclose(out) != 0) {
        perror("close");
        return 1;
    }
    return fallen;
}
