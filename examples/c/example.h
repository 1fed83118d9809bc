/*
 * What the C examples (paper.c, samples.c, imu.c) share: the closed loop of
 * the paper scenario (IV-B) through twmr's C API, without a heap. The true
 * robot carries the 3 kg load (the default parameters) that the
 * controller's model does not know (the observers find it); it starts
 * balanced at rest with the arm horizontal; 21 s at 1 kHz, the plant
 * integrated by RK4 at four substeps per tick, the true robot's motors
 * clamping the torques to its limits. The controller and the plant live in
 * static storage.
 *
 * Command line of each: NAME [KIND [TORQUES_FILE [OPTION=VALUE ...]]].
 * KIND is a controller kind (pfc, the default, cascade, lqr, mpc: the
 * library's list, twmr_controller_kind_name); TORQUES_FILE ("-" for none)
 * receives the torques of every tick as raw native doubles, [tau_r, tau_l,
 * tau_a] per tick; each OPTION=VALUE sets an option of the controller by
 * its Python name, in the order given (preset=ideal, t_clrt=0.5,
 * preview=false, n_h=2, speed_estimate=fused, output_weights=1,0.3): the
 * same controller as Python's PfcController(preset="ideal", ...).
 *
 * Every function is `static inline`, so that an example which does not use
 * one compiles without a warning.
 */
#ifndef TWMR_EXAMPLE_H
#define TWMR_EXAMPLE_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "twmr.h"

/* C99 storage aligned for a double (TWMR_STORAGE_ALIGN is 8), large enough
 * for a controller of any kind (the MPC's 31 KiB), since the kind comes
 * from the command line; a firmware that runs one kind reserves
 * twmr_controller_size_for(kind) bytes (4.6 KiB for the PFC). */
static union {
    double align;
    unsigned char bytes[TWMR_CONTROLLER_STORAGE_SIZE];
} controller_storage;
static union {
    double align;
    unsigned char bytes[TWMR_PLANT_STORAGE_SIZE];
} plant_storage;

/* One run of an example. */
typedef struct {
    /* The controller's name on the command line ("pfc" by default). */
    const char *name;
    /* The true robot (the plant's parameters). */
    TwmrRobotParams robot;
    TwmrController *controller;
    TwmrPlant *plant;
    /* The torques file, or NULL. */
    FILE *out;
    /* The state (8 doubles, see twmr.h). */
    double x[8];
    /* The sampling period, the plant's substep (s) and the run's ticks. */
    double ts, dt;
    long n_ticks;
    /* The torques of the last tick (after the motors' clamp) and its
     * internal signals. */
    double tau[3];
    TwmrTickInfo info;
} Example;

/* Clamp to [-lim, lim], NaN to 0: the true robot's motors. */
static inline double example_clamp(double x, double lim) {
    if (x != x) return 0.0;
    return x > lim ? lim : (x < -lim ? -lim : x);
}

/* 0 for TWMR_STATUS_OK; else print what failed and return 1. */
static inline int example_check(TwmrStatus s, const char *what) {
    if (s != TWMR_STATUS_OK) {
        fprintf(stderr, "%s: %s\n", what, twmr_status_message(s));
        return 1;
    }
    return 0;
}

/* Print the usage line with the library's controller kinds; returns 2. */
static inline int example_usage(const char *program) {
    size_t i;
    fprintf(stderr, "usage: %s [", program);
    for (i = 0; twmr_controller_kind_name(i) != NULL; ++i)
        fprintf(stderr, "%s%s", i > 0 ? "|" : "", twmr_controller_kind_name(i));
    fprintf(stderr, " [TORQUES_FILE|- [OPTION=VALUE ...]]]\n");
    return 2;
}

/* Set the option of `arg`, "NAME=VALUE", by the setter of the kind of value
 * the option takes (twmr_controller_option_kind): a number, true/false, a
 * whole number, a name, or two numbers "A,B". Returns 0, or 1 (with a
 * message) if the option is unknown, the value does not parse or the
 * controller refuses it. */
static inline int example_set_option(TwmrController *c, const char *arg) {
    char name[64], *end = NULL;
    const char *value = strchr(arg, '=');
    uint32_t kind;
    /* A value that does not parse as the option's kind is of another kind. */
    TwmrStatus s = TWMR_STATUS_WRONG_VALUE_KIND;
    double x, y;
    size_t n = value != NULL ? (size_t)(value - arg) : 0;

    if (value == NULL || n == 0 || n >= sizeof name) {
        fprintf(stderr, "option %s: expected NAME=VALUE\n", arg);
        return 1;
    }
    memcpy(name, arg, n);
    name[n] = '\0';
    ++value;
    if (example_check(twmr_controller_option_kind(c, name, &kind), name)) return 1;
    switch (kind) {
    case TWMR_OPTION_KIND_NUMBER:
        x = strtod(value, &end);
        if (end != value && *end == '\0') s = twmr_controller_set_option(c, name, x);
        break;
    case TWMR_OPTION_KIND_FLAG:
        if (strcmp(value, "true") == 0 || strcmp(value, "false") == 0)
            s = twmr_controller_set_option_flag(c, name, strcmp(value, "true") == 0);
        break;
    case TWMR_OPTION_KIND_COUNT:
        if (*value >= '0' && *value <= '9') {
            unsigned long long k = strtoull(value, &end, 10);
            if (*end == '\0') s = twmr_controller_set_option_count(c, name, (uint64_t)k);
        }
        break;
    case TWMR_OPTION_KIND_NAME:
        s = twmr_controller_set_option_name(c, name, value);
        break;
    case TWMR_OPTION_KIND_PAIR:
        x = strtod(value, &end);
        if (end != value && *end == ',') {
            const char *second = end + 1;
            y = strtod(second, &end);
            if (end != second && *end == '\0') s = twmr_controller_set_option_pair(c, name, x, y);
        }
        break;
    default:
        break;
    }
    if (s != TWMR_STATUS_OK) {
        fprintf(stderr, "option %s: %s\n", arg, twmr_status_message(s));
        return 1;
    }
    return 0;
}

/* Read the command line, build the plant and the controller (of the kind
 * and with the options it names), put the robot at rest balanced with the
 * arm horizontal and reset the controller with `command`. Returns 0, 1 on
 * an error, 2 on a bad command line. */
static inline int example_start(Example *e, int argc, char **argv, const TwmrCommand *command) {
    TwmrRobotParams model;
    TwmrStatus s;
    double tau_hold[3];
    int i;

    memset(e, 0, sizeof *e);
    e->name = argc > 1 ? argv[1] : "pfc";

    /* The real robot carries the 3 kg load (the default parameters); the
     * controller believes there is none. */
    if (example_check(twmr_robot_params_default(&e->robot), "params")) return 1;
    model = e->robot;
    model.load_mass = 0.0;

    if (example_check(twmr_plant_init(&plant_storage, sizeof plant_storage, &e->robot, &e->plant),
                      "plant"))
        return 1;
    /* The controller of this kind with its defaults (Python's). */
    s = twmr_controller_init(&controller_storage, sizeof controller_storage, &model, e->name,
                             &e->controller);
    if (s == TWMR_STATUS_UNKNOWN_NAME) return example_usage(argv[0]);
    if (example_check(s, "controller")) return 1;
    /* Then its options, each rebuilding it (before the reset). */
    for (i = 3; i < argc; ++i)
        if (example_set_option(e->controller, argv[i])) return 2;
    if (argc > 2 && strcmp(argv[2], "-") != 0 && (e->out = fopen(argv[2], "wb")) == NULL) {
        perror(argv[2]);
        return 1;
    }
    /* Balanced at rest with the arm horizontal. */
    if (example_check(twmr_plant_equilibrium(e->plant, TWMR_ARM_HORIZONTAL, e->x, tau_hold),
                      "equilibrium"))
        return 1;
    if (example_check(twmr_controller_reset(e->controller, command, e->x), "reset")) return 1;

    e->ts = twmr_controller_ts(e->controller);
    e->dt = e->ts / 4.0;
    e->n_ticks = lround(21.0 / e->ts);
    return 0;
}

/* After a tick wrote e->tau: the motors' clamp, the signals, the file. */
static inline int example_ticked(Example *e) {
    e->tau[0] = example_clamp(e->tau[0], e->robot.wheel_torque_limit);
    e->tau[1] = example_clamp(e->tau[1], e->robot.wheel_torque_limit);
    e->tau[2] = example_clamp(e->tau[2], e->robot.arm_torque_limit);
    if (example_check(twmr_controller_info(e->controller, &e->info), "info")) return 1;
    if (e->out != NULL && fwrite(e->tau, sizeof e->tau[0], 3, e->out) != 3) {
        perror("write");
        return 1;
    }
    return 0;
}

/* Tick k at t = k ts: the controller's torques, clamped by the true robot's
 * motors (the controller already keeps to its model's limits, which are the
 * same here), into e->tau, its signals into e->info, the torques to the
 * file. Returns 0, or 1 on an error. */
static inline int example_tick(Example *e, long k) {
    double t = (double)k * e->ts;
    if (example_check(twmr_controller_tick(e->controller, t, e->x, e->tau), "tick")) return 1;
    return example_ticked(e);
}

/* The plant over one tick with e->tau held: four RK4 substeps. Sets
 * *fallen when the pitch is past 75 degrees (or NaN). Returns 0, or 1 on an
 * error. */
static inline int example_advance(Example *e, int *fallen) {
    const double fall_angle = 75.0 * (2.0 * TWMR_ARM_HORIZONTAL) / 180.0;
    int sub;
    for (sub = 0; sub < 4; ++sub) {
        if (example_check(twmr_plant_step(e->plant, e->x, e->tau, 0.0, 0.0, e->dt,
                                          TWMR_INTEGRATOR_RK4, e->x),
                          "plant step"))
            return 1;
    }
    *fallen = isnan(e->x[2]) || fabs(e->x[2]) > fall_angle;
    return 0;
}

/* End the objects' lives and close the torques file. Returns 0, or 1 if the
 * file could not be written. */
static inline int example_finish(Example *e) {
    twmr_controller_drop(e->controller);
    twmr_plant_drop(e->plant);
    if (e->out != NULL && fclose(e->out) != 0) {
        perror("close");
        return 1;
    }
    return 0;
}

#endif /* TWMR_EXAMPLE_H */
