/*
 * The parameter table and its compile step: flightsw/parameters.py's build_params in
 * C, for a flight computer that takes parameter values (a MAVLink PARAM_SET, a
 * parameter file) rather than a compiled structure from the ground.
 *
 * The rows are generated from the reference's table (trigger_table.h); the rules are
 * the reference's: each value inside its allowed range (an open end excluded), a whole
 * number where the parameter counts, the seven cross-checks, and durations to whole
 * ticks by seconds_to_ticks (a product within TICK_TOLERANCE of a whole number is that
 * number). tests/differential/test_c_parameters.py compiles random tables with both.
 */
#include <math.h>

#include "trigger.h"
#include "trigger_table.h"

const trigger_parameter_t TRIGGER_PARAMETERS[TRIGGER_N_PARAMETERS] = {TRIGGER_PARAMETER_ROWS};

#define TICK_TOLERANCE 1e-9

/* flightsw.parameters.seconds_to_ticks: ceil (a time that must pass) or floor (a bound
 * not to exceed) of seconds * rate, and at least ``minimum``. */
static int64_t seconds_to_ticks(double seconds, double rate_hz, bool round_up, int64_t minimum)
{
    double product = seconds * rate_hz;
    double ticks = round_up ? ceil(product - TICK_TOLERANCE) : floor(product + TICK_TOLERANCE);
    int64_t t = (int64_t)ticks;
    return t > minimum ? t : minimum;
}

static bool row_valid(const trigger_parameter_t *p, double v)
{
    if (!isfinite(v)) {
        return false;
    }
    if (p->whole && floor(v) != v) {
        return false;
    }
    bool low = v < p->minimum || (p->open_minimum && v == p->minimum);
    bool high = v > p->maximum || (p->open_maximum && v == p->maximum);
    return !(low || high);
}

/* A cross-check over rows a, b (and c; -1 for none) that runs only when each of them is
 * individually valid; a failure marks them all. */
static void cross(uint64_t *bad, uint64_t row_bad, int32_t a, int32_t b, int32_t c, bool ok)
{
    uint64_t rows = ((uint64_t)1 << a) | ((uint64_t)1 << b) | (c >= 0 ? (uint64_t)1 << c : 0u);
    if ((row_bad & rows) == 0u && !ok) {
        *bad |= rows;
    }
}

int32_t trigger_params_compile(const double raw[TRIGGER_N_PARAMETERS], trigger_params_t *params,
                               uint64_t *bad)
{
    uint64_t row_bad = 0u;
    for (int32_t i = 0; i < TRIGGER_N_PARAMETERS; i++) {
        if (!row_valid(&TRIGGER_PARAMETERS[i], raw[i])) {
            row_bad |= (uint64_t)1 << i;
        }
    }
    uint64_t b = row_bad;
    const double *v = raw;
    cross(&b, row_bad, TRIGGER_P_VALID_MIN_MPS2, TRIGGER_P_ONSET_THRESHOLD_MPS2,
          TRIGGER_P_VALID_MAX_MPS2,
          v[TRIGGER_P_VALID_MIN_MPS2] < v[TRIGGER_P_ONSET_THRESHOLD_MPS2] &&
              v[TRIGGER_P_ONSET_THRESHOLD_MPS2] < v[TRIGGER_P_VALID_MAX_MPS2]);
    cross(&b, row_bad, TRIGGER_P_ONSET_THRESHOLD_MPS2, TRIGGER_P_MIN_PEAK_MPS2, -1,
          v[TRIGGER_P_ONSET_THRESHOLD_MPS2] < v[TRIGGER_P_MIN_PEAK_MPS2]);
    cross(&b, row_bad, TRIGGER_P_DEPLOY_VOTE_M, TRIGGER_P_DEPLOY_VOTE_N, -1,
          !(v[TRIGGER_P_DEPLOY_VOTE_M] > v[TRIGGER_P_DEPLOY_VOTE_N]));
    if ((row_bad & (((uint64_t)1 << TRIGGER_P_PEAK_PERSISTENCE_S) |
                    ((uint64_t)1 << TRIGGER_P_SAMPLE_RATE_HZ))) == 0u) {
        cross(&b, row_bad, TRIGGER_P_PEAK_PERSISTENCE_S, TRIGGER_P_SAMPLE_RATE_HZ, -1,
              seconds_to_ticks(v[TRIGGER_P_PEAK_PERSISTENCE_S], v[TRIGGER_P_SAMPLE_RATE_HZ],
                               true, 1) <= TRIGGER_PERSISTENCE_MAX);
    }
    cross(&b, row_bad, TRIGGER_P_PEAK_WINDOW_MIN_S, TRIGGER_P_PEAK_WINDOW_MAX_S, -1,
          v[TRIGGER_P_PEAK_WINDOW_MIN_S] < v[TRIGGER_P_PEAK_WINDOW_MAX_S]);
    cross(&b, row_bad, TRIGGER_P_PEAK_VELOCITY_LOSS_MIN_FRACTION,
          TRIGGER_P_PEAK_VELOCITY_LOSS_MAX_FRACTION, -1,
          v[TRIGGER_P_PEAK_VELOCITY_LOSS_MIN_FRACTION] <
              v[TRIGGER_P_PEAK_VELOCITY_LOSS_MAX_FRACTION]);
    cross(&b, row_bad, TRIGGER_P_DEPLOY_RATIO, TRIGGER_P_AOA_BIAS, -1,
          v[TRIGGER_P_DEPLOY_RATIO] * (1.0 - v[TRIGGER_P_AOA_BIAS]) < 1.0);
    *bad = b;
    if (b != 0u) {
        return TRIGGER_ERR_PARAMS;
    }
    double rate = v[TRIGGER_P_SAMPLE_RATE_HZ];
    double ve = v[TRIGGER_P_EXPECTED_ENTRY_VELOCITY_MPS];
    trigger_params_t p;
    p.sample_rate_hz = rate;
    p.sample_period_s = 1.0 / rate;
    p.n_channels = (int32_t)v[TRIGGER_P_N_CHANNELS];
    p.valid_min_mps2 = v[TRIGGER_P_VALID_MIN_MPS2];
    p.valid_max_mps2 = v[TRIGGER_P_VALID_MAX_MPS2];
    p.stuck_ticks = seconds_to_ticks(v[TRIGGER_P_STUCK_TIME_S], rate, true, 1);
    p.disagree_abs_mps2 = v[TRIGGER_P_DISAGREE_ABS_MPS2];
    p.disagree_fraction = v[TRIGGER_P_DISAGREE_FRACTION];
    p.disagree_ticks = seconds_to_ticks(v[TRIGGER_P_DISAGREE_TIME_S], rate, true, 1);
    p.filter_kind = (int32_t)v[TRIGGER_P_FILTER_KIND];
    p.filter_length = (int32_t)v[TRIGGER_P_FILTER_LENGTH];
    p.filter_alpha = 1.0 - exp(-1.0 / (rate * v[TRIGGER_P_FILTER_TIME_CONSTANT_S]));
    p.onset_threshold_mps2 = v[TRIGGER_P_ONSET_THRESHOLD_MPS2];
    p.onset_ticks = seconds_to_ticks(v[TRIGGER_P_ONSET_TIME_S], rate, true, 1);
    p.peak_persistence_ticks = seconds_to_ticks(v[TRIGGER_P_PEAK_PERSISTENCE_S], rate, true, 1);
    p.peak_hysteresis_fraction = v[TRIGGER_P_PEAK_HYSTERESIS_FRACTION];
    p.peak_confirm_ticks = seconds_to_ticks(v[TRIGGER_P_PEAK_CONFIRM_TIME_S], rate, true, 1);
    p.min_peak_mps2 = v[TRIGGER_P_MIN_PEAK_MPS2];
    p.rise_margin_fraction = v[TRIGGER_P_RISE_MARGIN_FRACTION];
    p.deploy_ratio = v[TRIGGER_P_DEPLOY_RATIO];
    p.aoa_bias = v[TRIGGER_P_AOA_BIAS];
    p.deploy_threshold_factor = v[TRIGGER_P_DEPLOY_RATIO] * (1.0 - v[TRIGGER_P_AOA_BIAS]);
    p.deploy_vote_m = (int32_t)v[TRIGGER_P_DEPLOY_VOTE_M];
    p.deploy_vote_n = (int32_t)v[TRIGGER_P_DEPLOY_VOTE_N];
    p.backup_delay_ticks = seconds_to_ticks(v[TRIGGER_P_BACKUP_DELAY_S], rate, true, 1);
    p.backup_kind = (int32_t)v[TRIGGER_P_BACKUP_KIND];
    p.backup_after_peak_ticks = seconds_to_ticks(v[TRIGGER_P_BACKUP_AFTER_PEAK_S], rate, true, 1);
    p.backup_velocity_loss_mps = v[TRIGGER_P_BACKUP_VELOCITY_LOSS_FRACTION] * ve;
    p.arm_timeout_ticks = seconds_to_ticks(v[TRIGGER_P_ARM_TIMEOUT_S], rate, true, 1);
    p.peak_window_min_ticks = seconds_to_ticks(v[TRIGGER_P_PEAK_WINDOW_MIN_S], rate, false, 0);
    p.peak_window_max_ticks = seconds_to_ticks(v[TRIGGER_P_PEAK_WINDOW_MAX_S], rate, true, 1);
    p.peak_velocity_loss_min_mps = v[TRIGGER_P_PEAK_VELOCITY_LOSS_MIN_FRACTION] * ve;
    p.peak_velocity_loss_max_mps = v[TRIGGER_P_PEAK_VELOCITY_LOSS_MAX_FRACTION] * ve;
    *params = p;
    return TRIGGER_OK;
}
