/*
 * Test driver of the C trigger (not flight code: it uses stdio and the clock).
 *
 * Reads records from stdin, native byte order, each an int64 tag then its payload:
 *   1 parameters  33 doubles (trigger_params_from_values), then trigger_init
 *   2 command     int64 tick, int64 command
 *   3 frame       int64 tick, 3 doubles (m/s^2), int64 flags (TRIGGER_FLAG_*)
 *   4 raw table   32 doubles (trigger_params_compile)
 * and writes one row of 30 doubles per record: for 2 and 3 the four outputs
 * (trigger_command_values / trigger_step_values) then the 26 telemetry values; for 1
 * zeros then the initial telemetry; for 4 the status and the bad-row mask, then zeros
 * (the compiled values are compared in process: tests/differential).
 *
 * With --state each row is followed by the state's bytes (trigger_state_t, after the
 * record), for a comparison of every field (tools/c_mutation.py).
 *
 * With --time it also measures trigger_step: each frame is stepped REPEATS times from
 * the same state and the fastest taken (so a preempted run does not count), and the
 * slowest frame's time, the mean and the slowest frame's record index (from 0) are
 * printed to stderr.
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime */

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "trigger.h"

#define REPEATS 5
#define ROW 30

static int read_all(void *p, size_t n) { return fread(p, 1, n, stdin) == n; }

static double now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static int with_state;

static void emit(const int64_t out[4], const trigger_state_t *s, const trigger_params_t *p)
{
    double row[ROW];
    for (int i = 0; i < 4; i++) {
        row[i] = (double)out[i];
    }
    trigger_telemetry_values(s, p, row + 4);
    fwrite(row, sizeof row, 1, stdout);
    if (with_state) {
        fwrite(s, sizeof *s, 1, stdout);
    }
}

int main(int argc, char **argv)
{
    int timing = argc > 1 && strcmp(argv[1], "--time") == 0;
    with_state = argc > 1 && strcmp(argv[1], "--state") == 0;
    trigger_state_t state;
    trigger_params_t params;
    memset(&state, 0, sizeof state);
    memset(&params, 0, sizeof params);
    double worst = 0.0;
    double total = 0.0;
    long steps = 0;
    long record = 0;
    long worst_record = -1;
    int64_t tag;
    while (read_all(&tag, sizeof tag)) {
        int64_t out[4] = {0, 0, 0, 0};
        if (tag == 1) {
            double v[TRIGGER_N_PARAMS_VALUES];
            if (!read_all(v, sizeof v)) {
                return 3;
            }
            trigger_params_from_values(v, &params);
            trigger_init(&state, &params);
            emit(out, &state, &params);
        } else if (tag == 2) {
            int64_t c[2];
            if (!read_all(c, sizeof c)) {
                return 3;
            }
            if (trigger_command_values(&state, &params, c[0], (int32_t)c[1], out) != 0) {
                return 4;
            }
            emit(out, &state, &params);
        } else if (tag == 3) {
            int64_t tick;
            double a[3];
            int64_t flags;
            if (!read_all(&tick, sizeof tick) || !read_all(a, sizeof a) ||
                !read_all(&flags, sizeof flags)) {
                return 3;
            }
            if (timing) {
                double best = 1e300;
                for (int r = 0; r < REPEATS; r++) {
                    trigger_state_t trial = state;
                    double t0 = now_ns();
                    trigger_step_values(&trial, &params, tick, a[0], a[1], a[2],
                                        (uint32_t)flags, out);
                    double dt = now_ns() - t0;
                    best = dt < best ? dt : best;
                }
                if (best > worst) {
                    worst = best;
                    worst_record = record;
                }
                total += best;
                steps++;
            }
            if (trigger_step_values(&state, &params, tick, a[0], a[1], a[2], (uint32_t)flags,
                                    out) != 0) {
                return 4;
            }
            emit(out, &state, &params);
        } else if (tag == 4) {
            double raw[TRIGGER_N_PARAMETERS];
            if (!read_all(raw, sizeof raw)) {
                return 3;
            }
            trigger_params_t p;
            uint64_t bad = 0;
            memset(&p, 0, sizeof p);
            double row[ROW];
            memset(row, 0, sizeof row);
            row[0] = trigger_params_compile(raw, &p, &bad);
            row[1] = (double)bad;
            fwrite(row, sizeof row, 1, stdout);
            if (with_state) {
                fwrite(&state, sizeof state, 1, stdout);
            }
        } else {
            return 3;
        }
        record++;
    }
    if (timing) {
        fprintf(stderr, "steps %ld worst_ns %.1f mean_ns %.1f worst_record %ld\n", steps, worst,
                steps ? total / (double)steps : 0.0, worst_record);
    }
    return 0;
}
