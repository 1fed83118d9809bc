/*
 * A sampled command through twmr's C API, without a heap: the paper's motion
 * (the trapezoid (50) after a 1 s hold, to 75 m) given as 22 waypoints, one
 * per second, with a yaw turn to 0.4 rad from 7 s to 11 s, interpolated by a
 * cubic spline. The firmware's own fixed-capacity array holds the fitted
 * knots (`twmr_samples_fit`), and the controller reads them from there at
 * every tick. The robot and the loop are those of paper.c: a 3 kg load the
 * controller's model does not know, 21 s at 1 kHz, RK4 at four substeps per
 * tick. The same run as Python's
 *     twmr.simulate(Scenario(command=Samples(t, d, interpolation="spline",
 *                                            phi=phi), ...), controller)
 * and its torques are bit-identical to it (tests/test_c_example.py).
 *
 * Usage: samples [pfc|cascade|lqr [TORQUES_FILE]]
 * TORQUES_FILE receives the torques of every tick as raw native doubles,
 * [tau_r, tau_l, tau_a] per tick.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "twmr.h"

#define N_SAMPLES 22
/* The firmware's capacity: more knots than this command needs. */
#define KNOT_CAPACITY 64

static union {
    double align;
    unsigned char bytes[TWMR_CONTROLLER_STORAGE_SIZE];
} controller_storage;
static union {
    double align;
    unsigned char bytes[TWMR_PLANT_STORAGE_SIZE];
} plant_storage;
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
    double t_s[N_SAMPLES], d_s[N_SAMPLES], phi_s[N_SAMPLES];
    double x[8], tau[3], tau_hold[3];
    const double pi = 2.0 * TWMR_ARM_HORIZONTAL;
    FILE *out = NULL;
    double ts, dt, sq = 0.0, max_err = 0.0, err = 0.0, max_yaw = 0.0;
    long k, n_ticks;
    int i, sub, fallen = 0;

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

    /* The waypoints, then the fit into the firmware's knot array. */
    for (i = 0; i < N_SAMPLES; ++i) {
        t_s[i] = (double)i;
        d_s[i] = paper_position(t_s[i]);
        phi_s[i] = (i >= 7 && i <= 11) ? 0.4 : 0.0;
    }
    if (check(twmr_samples_fit(t_s, d_s, phi_s, N_SAMPLES, TWMR_INTERPOLATION_SPLINE, knots,
                               KNOT_CAPACITY),
              "fit"))
        return 1;
    if (check(twmr_command_samples(knots, N_SAMPLES, &command), "command")) return 1;

    if (check(twmr_robot_params_default(&robot), "params")) return 1;
    model = robot;
    model.load_mass = 0.0;
    if (check(twmr_plant_init(&plant_storage, sizeof plant_storage, &robot, &plant), "plant"))
        return 1;
    if (check(twmr_controller_init(&controller_storage, sizeof controller_storage, &model,
                                   &options, &controller),
              "controller"))
        return 1;
    if (check(twmr_plant_equilibrium(plant, TWMR_ARM_HORIZONTAL, x, tau_hold), "equilibrium"))
        return 1;
    if (check(twmr_controller_reset(controller, &command, x), "reset")) return 1;

    ts = twmr_controller_ts(controller);
    dt = ts / 4.0;
    n_ticks = lround(21.0 / ts);
    for (k = 0; k < n_ticks; ++k) {
        double t = (double)k * ts;
        if (check(twmr_controller_tick(controller, t, x, tau), "tick")) return 1;
        tau[0] = clamp(tau[0], robot.wheel_torque_limit);
        tau[1] = clamp(tau[1], robot.wheel_torque_limit);
        tau[2] = clamp(tau[2], robot.arm_torque_limit);
        if (check(twmr_controller_info(controller, &info), "info")) return 1;
        if (out != NULL && fwrite(tau, sizeof tau[0], 3, out) != 3) {
            perror("write");
            return 1;
        }
        err = x[0] - info.d_cmd;
        sq += err * err;
        if (fabs(err) > max_err) max_err = fabs(err);
        if (fabs(x[1]) > max_yaw) max_yaw = fabs(x[1]);
        for (sub = 0; sub < 4; ++sub) {
            if (check(twmr_plant_step(plant, x, tau, 0.0, 0.0, dt, TWMR_INTEGRATOR_RK4, x),
                      "plant step"))
                return 1;
        }
        if (isnan(x[2]) || fabs(x[2]) > 75.0 * pi / 180.0) {
            fallen = 1;
            ++k;
            break;
        }
    }

    printf("controller            %s\n", argc > 1 ? argv[1] : "pfc");
    printf("samples               %d (%d knots of %d bytes)\n", N_SAMPLES, KNOT_CAPACITY,
           (int)sizeof knots[0]);
    printf("ticks                 %ld\n", k);
    printf("rms_position_error    %.6f m\n", sqrt(sq / (double)k));
    printf("max_position_error    %.6f m\n", max_err);
    printf("final_position_error  %.6f m\n", fabs(err));
    printf("max_abs_yaw           %.6f rad\n", max_yaw);
    printf("fallen                %d\n", fallen);

    twmr_controller_drop(controller);
    twmr_plant_drop(plant);
    if (out != NULL && fclose(out) != 0) {
        perror("close");
        return 1;
    }
    return fallen;
}
