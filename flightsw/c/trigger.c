/*
 * chute trigger in C99: the six stages of flightsw/trigger.py, statement for
 * statement, so that every output, event and telemetry field is bit-equal to the
 * reference (tests/differential). Where C would naturally write an expression
 * another way, the reference's order of floating-point operations is kept: it is
 * what makes the two equal, not merely close.
 *
 * min and max are Python's: min(a, b) is b only when b < a (so min(0.0, -0.0) is
 * 0.0), max(a, b) is b only when b > a. Ring indices wrap as Python's % does.
 */
#include "trigger.h"

#include <math.h>
#include <string.h>

typedef struct {
    int32_t source;
    int32_t target;
    int32_t event;
} transition_t;

/* The transition table (flightsw.trigger.TRANSITIONS, same rows). */
#define N_TRANSITIONS 15
static const transition_t TRANSITIONS[N_TRANSITIONS] = {
    {TRIGGER_MODE_SAFE, TRIGGER_MODE_ARMED, TRIGGER_EV_ARMED},
    {TRIGGER_MODE_ARMED, TRIGGER_MODE_SAFE, TRIGGER_EV_DISARMED},
    {TRIGGER_MODE_ENTRY_DETECTED, TRIGGER_MODE_SAFE, TRIGGER_EV_DISARMED},
    {TRIGGER_MODE_PEAK_PASSED, TRIGGER_MODE_SAFE, TRIGGER_EV_DISARMED},
    {TRIGGER_MODE_ARMED, TRIGGER_MODE_ENTRY_DETECTED, TRIGGER_EV_ENTRY_DETECTED},
    {TRIGGER_MODE_ENTRY_DETECTED, TRIGGER_MODE_PEAK_PASSED, TRIGGER_EV_PEAK_PASSED},
    {TRIGGER_MODE_PEAK_PASSED, TRIGGER_MODE_DEPLOY_COMMANDED, TRIGGER_EV_DEPLOY_RATIO},
    {TRIGGER_MODE_ENTRY_DETECTED, TRIGGER_MODE_DEPLOY_COMMANDED, TRIGGER_EV_DEPLOY_BACKUP_TIMER},
    {TRIGGER_MODE_PEAK_PASSED, TRIGGER_MODE_DEPLOY_COMMANDED, TRIGGER_EV_DEPLOY_BACKUP_TIMER},
    {TRIGGER_MODE_ENTRY_DETECTED, TRIGGER_MODE_DEPLOY_COMMANDED,
     TRIGGER_EV_DEPLOY_BACKUP_VELOCITY},
    {TRIGGER_MODE_PEAK_PASSED, TRIGGER_MODE_DEPLOY_COMMANDED, TRIGGER_EV_DEPLOY_BACKUP_VELOCITY},
    {TRIGGER_MODE_ARMED, TRIGGER_MODE_DEPLOY_COMMANDED, TRIGGER_EV_DEPLOY_ARM_TIMEOUT},
    {TRIGGER_MODE_ARMED, TRIGGER_MODE_DEPLOY_COMMANDED, TRIGGER_EV_DEPLOY_FORCED},
    {TRIGGER_MODE_ENTRY_DETECTED, TRIGGER_MODE_DEPLOY_COMMANDED, TRIGGER_EV_DEPLOY_FORCED},
    {TRIGGER_MODE_PEAK_PASSED, TRIGGER_MODE_DEPLOY_COMMANDED, TRIGGER_EV_DEPLOY_FORCED},
};

/* The fault each event latches (flightsw.trigger.EVENTS' fault column), as a bit. */
static const uint32_t FAULT_BITS[TRIGGER_EV_COUNT] = {
    [TRIGGER_EV_CHANNEL_VOTED_OUT] = 1u << TRIGGER_FAULT_VOTED_OUT,
    [TRIGGER_EV_CHANNEL_STALE] = 1u << TRIGGER_FAULT_STALE,
    [TRIGGER_EV_CHANNEL_PAIR_DISAGREE] = 1u << TRIGGER_FAULT_PAIR_DISAGREE,
    [TRIGGER_EV_DATA_INVALID] = 1u << TRIGGER_FAULT_INVALID_DATA,
    [TRIGGER_EV_SATURATION_START] = 1u << TRIGGER_FAULT_SATURATION,
    [TRIGGER_EV_SPIKE_REJECTED] = 1u << TRIGGER_FAULT_SPIKE,
    [TRIGGER_EV_SIGN_FAULT] = 1u << TRIGGER_FAULT_SIGN,
    [TRIGGER_EV_PEAK_OUTSIDE_TIME_WINDOW] = 1u << TRIGGER_FAULT_TIME_WINDOW,
    [TRIGGER_EV_PEAK_OUTSIDE_VELOCITY_WINDOW] = 1u << TRIGGER_FAULT_VELOCITY_WINDOW,
    [TRIGGER_EV_LATE_ARM_NO_RISE] = 1u << TRIGGER_FAULT_NO_RISE,
    [TRIGGER_EV_PEAK_IMPLAUSIBLE] = 1u << TRIGGER_FAULT_PEAK_IMPLAUSIBLE,
    [TRIGGER_EV_PEAK_FROM_SATURATION] = 1u << TRIGGER_FAULT_SATURATED_PEAK,
};

/* ---- helpers ------------------------------------------------------------------ */

static double py_min(double a, double b) { return b < a ? b : a; }
static double py_max(double a, double b) { return b > a ? b : a; }
static int64_t imax(int64_t a, int64_t b) { return b > a ? b : a; }
static int64_t imin(int64_t a, int64_t b) { return b < a ? b : a; }

static uint64_t bit(int32_t event) { return (uint64_t)1 << event; }

static uint32_t fault_of(int32_t event)
{
    return (event >= 0 && event < TRIGGER_EV_COUNT) ? FAULT_BITS[event] : 0u;
}

/* ``event`` raised: its bit in the mask, its fault (if any) latched. */
static void raise_event(uint64_t *ev, uint32_t *faults, int32_t event)
{
    *ev |= bit(event);
    *faults |= fault_of(event);
}

static bool latched(uint32_t faults, int32_t event) { return (faults & fault_of(event)) != 0u; }

static bool transition_allowed(int32_t source, int32_t target, int32_t event)
{
    for (int32_t i = 0; i < N_TRANSITIONS; i++) {
        if (TRANSITIONS[i].source == source && TRANSITIONS[i].target == target &&
            TRANSITIONS[i].event == event) {
            return true;
        }
    }
    return false;
}

/* Python's i % length (never negative), one turn without the division. */
static int64_t wrap(int64_t i, int64_t length)
{
    if (i >= length) {
        i -= length;
    } else if (i < 0) {
        i += length;
    }
    if (0 <= i && i < length) {
        return i;
    }
    int64_t r = i % length;
    return r < 0 ? r + length : r;
}

static double recent(const double *buf, int64_t pos, int64_t length, int64_t back)
{
    return buf[wrap(pos - 1 - back, length)];
}

static double window_mean(const double *buf, int64_t pos, int64_t count, int64_t length)
{
    double total = 0.0;
    for (int64_t j = 0; j < count && j < TRIGGER_RING_LEN; j++) {
        total += recent(buf, pos, length, j);
    }
    return total / (double)count;
}

static double window_min(const double *buf, int64_t pos, int64_t count, int64_t length)
{
    double low = recent(buf, pos, length, 0);
    for (int64_t j = 1; j < count && j < TRIGGER_RING_LEN; j++) {
        low = py_min(low, recent(buf, pos, length, j));
    }
    return low;
}

/* Median of the newest ``count`` samples by rank counting (no sort). */
static double window_median(const double *buf, int64_t pos, int64_t count, int64_t length)
{
    int64_t lo_rank = (count - 1) / 2;
    int64_t hi_rank = count / 2;
    double lo_val = 0.0;
    double hi_val = 0.0;
    for (int64_t a = 0; a < count && a < TRIGGER_RING_LEN; a++) {
        double xa = recent(buf, pos, length, a);
        int64_t less = 0;
        int64_t equal = 0;
        for (int64_t b = 0; b < count && b < TRIGGER_RING_LEN; b++) {
            double xb = recent(buf, pos, length, b);
            if (xb < xa) {
                less += 1;
            } else if (xb == xa) {
                equal += 1;
            }
        }
        if (less <= lo_rank && lo_rank < less + equal) {
            lo_val = xa;
        }
        if (less <= hi_rank && hi_rank < less + equal) {
            hi_val = xa;
        }
    }
    return 0.5 * (lo_val + hi_val);
}

static int32_t popcount(uint32_t bits)
{
    int32_t n = 0;
    for (int32_t i = 0; i < 32; i++) {
        n += (int32_t)((bits >> i) & 1u);
    }
    return n;
}

static double mid_value(double a, double b, double c)
{
    return py_max(py_min(a, b), py_min(py_max(a, b), c));
}

static bool sample_usable(double x, bool valid, const trigger_params_t *p)
{
    return valid && isfinite(x) && p->valid_min_mps2 <= x && x <= p->valid_max_mps2;
}

/* A persistence counter: consecutive ticks ``active`` has held (flightsw.persistence). */
static int64_t persistence(int64_t count, bool active, bool reset)
{
    if (active) {
        return count + 1;
    }
    return reset ? 0 : count;
}

static int32_t health_of(int32_t i, const trigger_params_t *p, bool in_service, bool ok,
                         bool sat, bool stale)
{
    if (i >= p->n_channels) {
        return TRIGGER_HEALTH_UNUSED;
    }
    if (!in_service) {
        return TRIGGER_HEALTH_VOTED_OUT;
    }
    if (!ok) {
        return TRIGGER_HEALTH_INVALID;
    }
    if (sat) {
        return TRIGGER_HEALTH_SATURATED;
    }
    if (stale) {
        return TRIGGER_HEALTH_STALE;
    }
    return TRIGGER_HEALTH_OK;
}

static void initial_channels(trigger_channels_t *ch, const trigger_params_t *p)
{
    memset(ch, 0, sizeof *ch);
    for (int32_t i = 0; i < TRIGGER_N_CHANNELS; i++) {
        ch->in_service[i] = p->n_channels > i;
        ch->health[i] = i < p->n_channels ? TRIGGER_HEALTH_OK : TRIGGER_HEALTH_UNUSED;
    }
}

static void initial_filter(trigger_filter_t *f) { memset(f, 0, sizeof *f); }

static void initial_peak(trigger_peak_t *pk, int64_t spikes_rejected)
{
    memset(pk, 0, sizeof *pk);
    pk->peak_tick = -1;
    pk->spikes_rejected = spikes_rejected;
}

static void initial_logic(trigger_logic_t *logic) { memset(logic, 0, sizeof *logic); }

void trigger_init(trigger_state_t *state, const trigger_params_t *params)
{
    memset(state, 0, sizeof *state);
    state->mode = TRIGGER_MODE_SAFE;
    state->tick = -1;
    state->deploy_reason = TRIGGER_REASON_NONE;
    state->deploy_tick = -1;
    state->arm_tick = -1;
    state->entry_tick = -1;
    initial_channels(&state->channels, params);
    state->quality.last_ok_tick = -1;
    state->quality.last_data_tick = -1;
    initial_filter(&state->filter);
    initial_peak(&state->peak, 0);
    initial_logic(&state->logic);
}

/* ---- stage 1: channel checks --------------------------------------------------- */

typedef struct {
    bool ok[TRIGGER_N_CHANNELS];
    bool saturated[TRIGGER_N_CHANNELS];
    int64_t same_ticks[TRIGGER_N_CHANNELS];
    double last_mps2[TRIGGER_N_CHANNELS];
    bool stale[TRIGGER_N_CHANNELS];
    bool use[TRIGGER_N_CHANNELS];
    int32_t n_use;
    bool any_saturated;
} channel_check_t;

static void check_channels(const trigger_channels_t *ch, const trigger_inputs_t *in,
                           const trigger_params_t *p, channel_check_t *c, uint64_t *ev,
                           uint32_t *faults)
{
    bool moving[TRIGGER_N_CHANNELS];
    for (int32_t i = 0; i < TRIGGER_N_CHANNELS; i++) {
        double x = in->accel_mps2[i];
        bool ok = sample_usable(x, in->valid[i], p);
        c->ok[i] = ok;
        c->saturated[i] = ok && in->saturated[i];
        /* a repeated value counts toward "stuck"; an invalid sample leaves the count */
        c->same_ticks[i] = persistence(ch->same_ticks[i], ok && x == ch->last_mps2[i], ok);
        c->last_mps2[i] = ok ? x : ch->last_mps2[i];
        moving[i] = ch->in_service[i] && ok && c->same_ticks[i] < p->stuck_ticks;
    }
    bool new_stale = false;
    bool recovered = false;
    for (int32_t i = 0; i < TRIGGER_N_CHANNELS; i++) {
        /* stuck: repeating one value while another channel in service moves */
        bool others = moving[(i + 1) % TRIGGER_N_CHANNELS] || moving[(i + 2) % TRIGGER_N_CHANNELS];
        c->stale[i] = ch->in_service[i] && c->ok[i] && c->same_ticks[i] >= p->stuck_ticks &&
                      others;
        new_stale = new_stale || (c->stale[i] && !ch->stale[i]);
        recovered = recovered || (ch->stale[i] && !c->stale[i] && c->ok[i]);
    }
    if (new_stale) {
        raise_event(ev, faults, TRIGGER_EV_CHANNEL_STALE);
    }
    if (recovered) {
        raise_event(ev, faults, TRIGGER_EV_CHANNEL_RECOVERED);
    }
    c->n_use = 0;
    c->any_saturated = false;
    for (int32_t i = 0; i < TRIGGER_N_CHANNELS; i++) {
        c->use[i] = ch->in_service[i] && c->ok[i] && !c->saturated[i] && !c->stale[i];
        c->n_use += c->use[i] ? 1 : 0;
        c->any_saturated = c->any_saturated || (ch->in_service[i] && c->saturated[i]);
    }
}

/* ---- stage 2: selection and vote ----------------------------------------------- */

static double select_and_vote(const trigger_channels_t *ch, const channel_check_t *c,
                              const trigger_inputs_t *in, bool deployed,
                              const trigger_params_t *p, trigger_channels_t *out,
                              uint64_t *ev, uint32_t *faults)
{
    const double *x = in->accel_mps2;
    double selected = 0.0;
    if (c->n_use == 3) {
        selected = mid_value(x[0], x[1], x[2]);
    } else if (c->n_use == 2) {
        if (c->use[0] && c->use[1]) {
            selected = 0.5 * (x[0] + x[1]);
        } else if (c->use[0]) {
            selected = 0.5 * (x[0] + x[2]);
        } else {
            selected = 0.5 * (x[1] + x[2]);
        }
    } else if (c->n_use == 1) {
        selected = c->use[0] ? x[0] : (c->use[1] ? x[1] : x[2]);
    }

    int64_t dis[TRIGGER_N_CHANNELS];
    for (int32_t i = 0; i < TRIGGER_N_CHANNELS; i++) {
        dis[i] = ch->disagree_ticks[i];
    }
    int64_t pair = ch->pair_disagree_ticks;
    if (!deployed) {
        double tol = py_max(p->disagree_abs_mps2, p->disagree_fraction * fabs(selected));
        if (c->n_use == 3) {
            for (int32_t i = 0; i < TRIGGER_N_CHANNELS; i++) {
                dis[i] = persistence(dis[i], fabs(x[i] - selected) > tol, true);
            }
            pair = 0;
        } else if (c->n_use == 2) {
            double a = c->use[0] ? x[0] : x[1];
            double b = !(c->use[0] && c->use[1]) ? x[2] : x[1];
            pair = persistence(pair, fabs(a - b) > tol, true);
            if (pair == p->disagree_ticks) {
                raise_event(ev, faults, TRIGGER_EV_CHANNEL_PAIR_DISAGREE);
            }
        }
    }
    bool voting = !deployed;
    bool any_out = false;
    for (int32_t i = 0; i < TRIGGER_N_CHANNELS; i++) {
        bool voted = voting && dis[i] >= p->disagree_ticks;
        bool in_service_now = ch->in_service[i] && !voted;
        any_out = any_out || (voted && ch->in_service[i]);
        out->in_service[i] = in_service_now;
        out->health[i] = health_of(i, p, in_service_now, c->ok[i], c->saturated[i],
                                   c->stale[i]);
        out->invalid_count[i] = ch->invalid_count[i] + ((!c->ok[i] && i < p->n_channels) ? 1 : 0);
        out->disagree_ticks[i] = dis[i];
        out->last_mps2[i] = c->last_mps2[i];
        out->same_ticks[i] = c->same_ticks[i];
        out->stale[i] = c->stale[i];
    }
    if (any_out) {
        raise_event(ev, faults, TRIGGER_EV_CHANNEL_VOTED_OUT);
    }
    out->pair_disagree_ticks = pair;
    return selected;
}

/* ---- stage 3: data quality ----------------------------------------------------- */

static double full_scale_low(double low, double x, bool counts)
{
    return counts ? py_min(low, x) : low;
}

static double assess_quality(const trigger_quality_t *q, int64_t prev_tick, int64_t tick,
                             const channel_check_t *c, const trigger_channels_t *channels,
                             const trigger_inputs_t *in, double selected,
                             const trigger_params_t *p, trigger_quality_t *out, uint64_t *ev,
                             uint32_t *faults)
{
    bool any_sat = c->any_saturated;
    bool sample_ok = c->n_use > 0 && !any_sat;
    bool no_data = c->n_use == 0 && !any_sat;
    bool had_data = q->sample_ok || q->saturated;
    if (no_data && (had_data || prev_tick < 0)) {
        raise_event(ev, faults, TRIGGER_EV_DATA_INVALID);
    }
    if (!no_data && !had_data && prev_tick >= 0) {
        raise_event(ev, faults, TRIGGER_EV_DATA_RESUMED);
    }
    if (any_sat && !q->saturated) {
        raise_event(ev, faults, TRIGGER_EV_SATURATION_START);
    }
    if (q->saturated && !any_sat) {
        raise_event(ev, faults, TRIGGER_EV_SATURATION_END);
    }
    double sat_value = 0.0;
    if (any_sat) {
        sat_value = p->valid_max_mps2;
        for (int32_t i = 0; i < TRIGGER_N_CHANNELS; i++) {
            sat_value = full_scale_low(sat_value, in->accel_mps2[i],
                                       channels->in_service[i] && c->saturated[i]);
        }
    }
    out->raw_mps2 = sample_ok ? selected : q->raw_mps2;
    out->sample_ok = sample_ok;
    out->saturated = any_sat;
    out->last_ok_tick = sample_ok ? tick : q->last_ok_tick;
    out->last_data_tick = (sample_ok || any_sat) ? tick : q->last_data_tick;
    out->invalid_samples = q->invalid_samples + (no_data ? 1 : 0);
    out->saturated_samples = q->saturated_samples + (any_sat ? 1 : 0);
    return sat_value;
}

/* ---- stage 4: the filter ------------------------------------------------------- */

static void run_filter(trigger_filter_t *f, bool active, bool sample_ok, double selected,
                       int64_t tick, int64_t last_ok_tick, const trigger_params_t *p)
{
    if (!(active && sample_ok)) {
        return;
    }
    int64_t flen = p->filter_length;
    if (last_ok_tick < 0 || tick - last_ok_tick > flen) {
        f->count = 0;
    }
    /* the first sample since arming or a restart seeds the first-order filter */
    bool first = f->count == 0;
    f->buf[f->pos & (TRIGGER_RING_LEN - 1)] = selected;
    f->pos = wrap(f->pos + 1, flen);
    f->count = imin(f->count + 1, flen);
    switch (p->filter_kind) {
    case TRIGGER_FILTER_BOXCAR:
        f->filtered_mps2 = window_mean(f->buf, f->pos, f->count, flen);
        break;
    case TRIGGER_FILTER_MEDIAN:
        f->filtered_mps2 = window_median(f->buf, f->pos, f->count, flen);
        break;
    case TRIGGER_FILTER_FIRST_ORDER:
        if (first) {
            f->filtered_mps2 = selected;
        } else {
            f->filtered_mps2 = f->filtered_mps2 + p->filter_alpha * (selected - f->filtered_mps2);
        }
        break;
    default:
        f->filtered_mps2 = selected;
        break;
    }
}

/* ---- stage 5: peak tracking ---------------------------------------------------- */

static void track_peak(trigger_peak_t *pk, int32_t mode, int64_t tick, int64_t entry_tick,
                       int64_t last_data_tick, double selected, double filtered,
                       bool sample_ok, bool any_sat, double sat_value,
                       const trigger_params_t *p, uint64_t *ev, uint32_t *faults)
{
    double prev_held = pk->held_peak_mps2;
    int64_t prev_sat_run = pk->sat_run;
    /* only a valid unsaturated sample ends a saturation run; a gap does not */
    pk->sat_run = persistence(pk->sat_run, any_sat, sample_ok);
    if (any_sat) {
        pk->sat_run_min_mps2 = prev_sat_run > 0 ? py_min(pk->sat_run_min_mps2, sat_value)
                                                : sat_value;
    } else if (sample_ok) {
        pk->sat_run_min_mps2 = 0.0;
    }
    int64_t ppt = p->peak_persistence_ticks;
    bool tracking = mode == TRIGGER_MODE_ENTRY_DETECTED || mode == TRIGGER_MODE_PEAK_PASSED;
    if (tracking) {
        /* sensed velocity loss since entry detection (a saturated tick adds its bound) */
        if (sample_ok || any_sat) {
            double value = sample_ok ? selected : sat_value;
            int64_t since = tick - imax(last_data_tick, entry_tick);
            pk->velocity_loss_mps = pk->velocity_loss_mps + value * (double)since *
                                    p->sample_period_s;
        }
        if (sample_ok) {
            pk->buf[pk->pos & (TRIGGER_RING_LEN - 1)] = filtered;
            pk->pos = wrap(pk->pos + 1, ppt);
            pk->count = imin(pk->count + 1, ppt);
            if (pk->count == ppt) {
                double sustained = window_min(pk->buf, pk->pos, pk->count, ppt);
                if (sustained > pk->held_peak_mps2) {
                    pk->held_peak_mps2 = sustained;
                    pk->peak_tick = tick;
                    pk->peak_velocity_loss_mps = pk->velocity_loss_mps;
                }
            }
            /* a raw excursion above the peak held before this sample that ends within
             * the persistence window is a spike (one that lasts it is a new peak) */
            if (mode == TRIGGER_MODE_PEAK_PASSED) {
                bool above = selected > py_max(prev_held, pk->sat_floor_mps2) *
                                            (1.0 + p->peak_hysteresis_fraction);
                if (!above && 0 < pk->excursion_count && pk->excursion_count < ppt) {
                    raise_event(ev, faults, TRIGGER_EV_SPIKE_REJECTED);
                    pk->spikes_rejected += 1;
                }
                pk->excursion_count = persistence(pk->excursion_count, above, true);
            }
        } else if (any_sat) {
            pk->count = 0; /* the persistence window restarts after saturation */
        }
        if (any_sat && pk->sat_run >= ppt && pk->sat_run_min_mps2 > pk->sat_floor_mps2) {
            pk->sat_floor_mps2 = pk->sat_run_min_mps2;
            if (pk->sat_floor_mps2 > pk->held_peak_mps2 &&
                !latched(*faults, TRIGGER_EV_PEAK_FROM_SATURATION)) {
                raise_event(ev, faults, TRIGGER_EV_PEAK_FROM_SATURATION);
            }
        }
    }
    if (tracking && py_max(pk->held_peak_mps2, pk->sat_floor_mps2) >
                        pk->entry_level_mps2 * (1.0 + p->rise_margin_fraction)) {
        pk->rise_seen = true;
    }
}

static void restart_peak(trigger_peak_t *pk, int64_t tick, double filtered)
{
    pk->pos = 0;
    pk->count = 0;
    pk->held_peak_mps2 = 0.0;
    pk->peak_tick = tick;
    pk->sat_floor_mps2 = 0.0;
    pk->entry_level_mps2 = filtered;
    pk->rise_seen = false;
    pk->velocity_loss_mps = 0.0;
    pk->peak_velocity_loss_mps = 0.0;
}

/* ---- stage 6: mode logic (each guard a named predicate) ------------------------ */

static bool arm_timeout_expired(int64_t tick, int64_t arm_tick, const trigger_params_t *p)
{
    return tick - arm_tick >= p->arm_timeout_ticks;
}

static bool backup_expired(int64_t tick, int64_t entry_tick, const trigger_params_t *p)
{
    return tick - entry_tick >= p->backup_delay_ticks;
}

static bool peak_timer_expired(int32_t mode, int64_t tick, int64_t peak_tick,
                               const trigger_params_t *p)
{
    return p->backup_kind == TRIGGER_BACKUP_PEAK_TIMER && mode == TRIGGER_MODE_PEAK_PASSED &&
           tick - peak_tick >= p->backup_after_peak_ticks;
}

static bool velocity_loss_reached(double velocity_loss_mps, const trigger_params_t *p)
{
    return p->backup_kind == TRIGGER_BACKUP_SENSED_VELOCITY &&
           velocity_loss_mps >= p->backup_velocity_loss_mps;
}

static bool onset_confirmed(int64_t n, const trigger_params_t *p) { return n >= p->onset_ticks; }
static bool sign_inverted(int64_t n, const trigger_params_t *p) { return n >= p->onset_ticks; }
static bool fall_confirmed(int64_t n, const trigger_params_t *p)
{
    return n >= p->peak_confirm_ticks;
}
static bool peak_plausible(double peak, const trigger_params_t *p)
{
    return peak >= p->min_peak_mps2;
}
/* The ratio condition: filtered <= deploy_ratio (1 - aoa_bias) peak (second note Eq 7). */
static bool below_threshold(double filtered, double peak, const trigger_params_t *p)
{
    return filtered <= p->deploy_threshold_factor * peak;
}
static bool vote_met(uint32_t vote_bits, const trigger_params_t *p)
{
    return popcount(vote_bits) >= p->deploy_vote_m;
}
static bool outside_time_window(int64_t peak_tick, int64_t entry_tick, const trigger_params_t *p)
{
    int64_t after = peak_tick - entry_tick;
    return after < p->peak_window_min_ticks || after > p->peak_window_max_ticks;
}
static bool outside_velocity_window(double dv, const trigger_params_t *p)
{
    return dv < p->peak_velocity_loss_min_mps || dv > p->peak_velocity_loss_max_mps;
}

typedef struct {
    int32_t mode;
    int32_t event;
    int32_t deploy_reason;
    int64_t entry_tick;
} decision_t;

static void decide_mode(const trigger_state_t *s, int64_t tick, trigger_logic_t *logic,
                        const trigger_peak_t *pk, double filtered, bool sample_ok,
                        bool any_sat, const trigger_params_t *p, decision_t *d,
                        uint64_t *ev, uint32_t *faults)
{
    int32_t mode = s->mode;
    d->mode = mode;
    d->event = 0;
    d->deploy_reason = s->deploy_reason;
    d->entry_tick = s->entry_tick;
    bool automatic_ok = !s->inhibited && !any_sat;
    bool tracking = mode == TRIGGER_MODE_ENTRY_DETECTED || mode == TRIGGER_MODE_PEAK_PASSED;
    double peak = py_max(pk->held_peak_mps2, pk->sat_floor_mps2);
    if (mode == TRIGGER_MODE_ARMED) {
        if (automatic_ok && arm_timeout_expired(tick, s->arm_tick, p)) {
            d->mode = TRIGGER_MODE_DEPLOY_COMMANDED;
            d->event = TRIGGER_EV_DEPLOY_ARM_TIMEOUT;
            d->deploy_reason = TRIGGER_REASON_ARM_TIMEOUT;
        } else if (sample_ok) {
            logic->onset_count = persistence(logic->onset_count,
                                             filtered > p->onset_threshold_mps2, true);
            logic->sign_count = persistence(logic->sign_count,
                                            filtered < -p->onset_threshold_mps2, true);
            if (sign_inverted(logic->sign_count, p) && !latched(*faults, TRIGGER_EV_SIGN_FAULT)) {
                raise_event(ev, faults, TRIGGER_EV_SIGN_FAULT);
            }
            if (onset_confirmed(logic->onset_count, p)) {
                d->mode = TRIGGER_MODE_ENTRY_DETECTED;
                d->event = TRIGGER_EV_ENTRY_DETECTED;
                d->entry_tick = tick;
            }
        }
    } else if (tracking && automatic_ok && velocity_loss_reached(pk->velocity_loss_mps, p)) {
        d->mode = TRIGGER_MODE_DEPLOY_COMMANDED;
        d->event = TRIGGER_EV_DEPLOY_BACKUP_VELOCITY;
        d->deploy_reason = TRIGGER_REASON_BACKUP_VELOCITY;
    } else if (tracking && automatic_ok &&
               (backup_expired(tick, d->entry_tick, p) ||
                peak_timer_expired(mode, tick, pk->peak_tick, p))) {
        d->mode = TRIGGER_MODE_DEPLOY_COMMANDED;
        d->event = TRIGGER_EV_DEPLOY_BACKUP_TIMER;
        d->deploy_reason = TRIGGER_REASON_BACKUP_TIMER;
    } else if (mode == TRIGGER_MODE_ENTRY_DETECTED && sample_ok) {
        logic->fall_count = persistence(
            logic->fall_count, filtered < peak * (1.0 - p->peak_hysteresis_fraction), true);
        if (fall_confirmed(logic->fall_count, p)) {
            if (peak_plausible(peak, p)) {
                d->mode = TRIGGER_MODE_PEAK_PASSED;
                d->event = TRIGGER_EV_PEAK_PASSED;
                logic->fall_count = 0;
                logic->vote_bits = 0;
                if (outside_time_window(pk->peak_tick, d->entry_tick, p)) {
                    raise_event(ev, faults, TRIGGER_EV_PEAK_OUTSIDE_TIME_WINDOW);
                }
                if (outside_velocity_window(pk->peak_velocity_loss_mps, p)) {
                    raise_event(ev, faults, TRIGGER_EV_PEAK_OUTSIDE_VELOCITY_WINDOW);
                }
                if (!pk->rise_seen) {
                    raise_event(ev, faults, TRIGGER_EV_LATE_ARM_NO_RISE);
                }
            } else if (!latched(*faults, TRIGGER_EV_PEAK_IMPLAUSIBLE)) {
                raise_event(ev, faults, TRIGGER_EV_PEAK_IMPLAUSIBLE);
            }
        }
    } else if (mode == TRIGGER_MODE_PEAK_PASSED && sample_ok) {
        uint32_t mask = (1u << p->deploy_vote_n) - 1u;
        logic->vote_bits = ((logic->vote_bits << 1) |
                            (below_threshold(filtered, peak, p) ? 1u : 0u)) & mask;
        if (automatic_ok && pk->rise_seen && vote_met(logic->vote_bits, p)) {
            d->mode = TRIGGER_MODE_DEPLOY_COMMANDED;
            d->event = TRIGGER_EV_DEPLOY_RATIO;
            d->deploy_reason = TRIGGER_REASON_RATIO;
        }
    }
}

/* ---- the step ------------------------------------------------------------------ */

int32_t trigger_step(trigger_state_t *state, const trigger_inputs_t *inputs,
                     const trigger_params_t *params, trigger_outputs_t *outputs)
{
    if (inputs->tick <= state->tick) {
        state->frames_rejected += 1;
        outputs->deploy = state->mode == TRIGGER_MODE_DEPLOY_COMMANDED;
        outputs->deploy_reason = state->deploy_reason;
        outputs->mode = state->mode;
        outputs->events = bit(TRIGGER_EV_FRAME_OUT_OF_ORDER);
        return TRIGGER_OK;
    }
    /* the new state is built beside the old one and committed whole */
    trigger_state_t next = *state;
    int64_t tick = inputs->tick;
    int32_t mode = state->mode;
    bool deployed = mode == TRIGGER_MODE_DEPLOY_COMMANDED;
    uint64_t ev = 0;
    uint32_t faults = state->faults;
    channel_check_t check;
    check_channels(&state->channels, inputs, params, &check, &ev, &faults);
    double selected = select_and_vote(&state->channels, &check, inputs, deployed, params,
                                      &next.channels, &ev, &faults);
    double sat_value = assess_quality(&state->quality, state->tick, tick, &check,
                                      &next.channels, inputs, selected, params, &next.quality,
                                      &ev, &faults);
    bool sample_ok = next.quality.sample_ok;
    bool any_sat = next.quality.saturated;
    bool active = mode == TRIGGER_MODE_ARMED || mode == TRIGGER_MODE_ENTRY_DETECTED ||
                  mode == TRIGGER_MODE_PEAK_PASSED;
    run_filter(&next.filter, active, sample_ok, selected, tick, state->quality.last_ok_tick,
               params);
    double filtered = next.filter.filtered_mps2;
    track_peak(&next.peak, mode, tick, state->entry_tick, state->quality.last_data_tick,
               selected, filtered, sample_ok, any_sat, sat_value, params, &ev, &faults);
    decision_t d;
    decide_mode(state, tick, &next.logic, &next.peak, filtered, sample_ok, any_sat, params, &d,
                &ev, &faults);
    if (d.event == TRIGGER_EV_ENTRY_DETECTED) {
        restart_peak(&next.peak, tick, filtered);
    }
    if (d.event != 0) {
        if (!transition_allowed(mode, d.mode, d.event)) {
            return TRIGGER_ERR_TRANSITION;
        }
        ev |= bit(d.event);
        if (d.mode == TRIGGER_MODE_DEPLOY_COMMANDED) {
            next.deploy_tick = tick;
        }
    }
    next.mode = d.mode;
    next.tick = tick;
    next.deploy_reason = d.deploy_reason;
    next.entry_tick = d.entry_tick;
    next.faults = faults;
    *state = next;
    outputs->deploy = d.mode == TRIGGER_MODE_DEPLOY_COMMANDED;
    outputs->deploy_reason = d.deploy_reason;
    outputs->mode = d.mode;
    outputs->events = ev;
    return TRIGGER_OK;
}

/* ---- commands: one handler each ------------------------------------------------ */

static int32_t respond(trigger_response_t *r, int32_t cmd, int32_t result, int32_t event)
{
    r->command = cmd;
    r->accepted = result == TRIGGER_RESULT_ACCEPTED;
    r->result = result;
    r->events = bit(event);
    return TRIGGER_OK;
}

static int32_t rejected(trigger_response_t *r, int32_t cmd, int32_t result)
{
    return respond(r, cmd, result, TRIGGER_EV_COMMAND_REJECTED);
}

static bool in_armed_mode(int32_t mode)
{
    return mode == TRIGGER_MODE_ARMED || mode == TRIGGER_MODE_ENTRY_DETECTED ||
           mode == TRIGGER_MODE_PEAK_PASSED;
}

/* ARM (safe only): sensor facts survive; decisions and latches do not. */
static int32_t cmd_arm(trigger_state_t *s, const trigger_command_t *c, const trigger_params_t *p,
                       trigger_response_t *r)
{
    if (s->mode != TRIGGER_MODE_SAFE) {
        return rejected(r, c->command, TRIGGER_RESULT_REJECTED_MODE);
    }
    if (!transition_allowed(s->mode, TRIGGER_MODE_ARMED, TRIGGER_EV_ARMED)) {
        return TRIGGER_ERR_TRANSITION;
    }
    trigger_channels_t fresh;
    initial_channels(&fresh, p);
    for (int32_t i = 0; i < TRIGGER_N_CHANNELS; i++) {
        s->channels.disagree_ticks[i] = 0;
        s->channels.in_service[i] = fresh.in_service[i];
        s->channels.stale[i] = false;
        s->channels.health[i] = fresh.health[i];
    }
    s->channels.pair_disagree_ticks = 0;
    s->quality.raw_mps2 = 0.0;
    s->quality.last_ok_tick = -1;
    s->quality.last_data_tick = -1;
    s->mode = TRIGGER_MODE_ARMED;
    s->deploy_reason = TRIGGER_REASON_NONE;
    s->deploy_tick = -1;
    s->arm_tick = c->tick;
    s->entry_tick = -1;
    s->faults = 0;
    initial_filter(&s->filter);
    initial_peak(&s->peak, s->peak.spikes_rejected);
    initial_logic(&s->logic);
    return respond(r, c->command, TRIGGER_RESULT_ACCEPTED, TRIGGER_EV_ARMED);
}

static int32_t cmd_disarm(trigger_state_t *s, const trigger_command_t *c, trigger_response_t *r)
{
    if (!in_armed_mode(s->mode)) {
        return rejected(r, c->command, TRIGGER_RESULT_REJECTED_MODE);
    }
    if (!transition_allowed(s->mode, TRIGGER_MODE_SAFE, TRIGGER_EV_DISARMED)) {
        return TRIGGER_ERR_TRANSITION;
    }
    s->mode = TRIGGER_MODE_SAFE;
    return respond(r, c->command, TRIGGER_RESULT_ACCEPTED, TRIGGER_EV_DISARMED);
}

static int32_t cmd_force_deploy(trigger_state_t *s, const trigger_command_t *c,
                                trigger_response_t *r)
{
    if (!in_armed_mode(s->mode)) {
        return rejected(r, c->command, TRIGGER_RESULT_REJECTED_MODE);
    }
    if (s->inhibited) {
        return rejected(r, c->command, TRIGGER_RESULT_REJECTED_INHIBITED);
    }
    if (!transition_allowed(s->mode, TRIGGER_MODE_DEPLOY_COMMANDED, TRIGGER_EV_DEPLOY_FORCED)) {
        return TRIGGER_ERR_TRANSITION;
    }
    s->mode = TRIGGER_MODE_DEPLOY_COMMANDED;
    s->deploy_reason = TRIGGER_REASON_FORCED;
    s->deploy_tick = c->tick;
    return respond(r, c->command, TRIGGER_RESULT_ACCEPTED, TRIGGER_EV_DEPLOY_FORCED);
}

static int32_t cmd_inhibit(trigger_state_t *s, const trigger_command_t *c, trigger_response_t *r)
{
    if (s->mode == TRIGGER_MODE_DEPLOY_COMMANDED) {
        return rejected(r, c->command, TRIGGER_RESULT_REJECTED_MODE);
    }
    if (s->inhibited) {
        return rejected(r, c->command, TRIGGER_RESULT_REJECTED_NO_CHANGE);
    }
    s->inhibited = true;
    return respond(r, c->command, TRIGGER_RESULT_ACCEPTED, TRIGGER_EV_INHIBITED);
}

static int32_t cmd_release_inhibit(trigger_state_t *s, const trigger_command_t *c,
                                   trigger_response_t *r)
{
    if (!s->inhibited) {
        return rejected(r, c->command, TRIGGER_RESULT_REJECTED_NO_CHANGE);
    }
    s->inhibited = false;
    return respond(r, c->command, TRIGGER_RESULT_ACCEPTED, TRIGGER_EV_INHIBIT_RELEASED);
}

int32_t trigger_command(trigger_state_t *state, const trigger_command_t *command,
                        const trigger_params_t *params, trigger_response_t *response)
{
    switch (command->command) {
    case TRIGGER_CMD_ARM:
        return cmd_arm(state, command, params, response);
    case TRIGGER_CMD_DISARM:
        return cmd_disarm(state, command, response);
    case TRIGGER_CMD_FORCE_DEPLOY:
        return cmd_force_deploy(state, command, response);
    case TRIGGER_CMD_INHIBIT:
        return cmd_inhibit(state, command, response);
    case TRIGGER_CMD_RELEASE_INHIBIT:
        return cmd_release_inhibit(state, command, response);
    default:
        return rejected(response, command->command, TRIGGER_RESULT_REJECTED_UNKNOWN);
    }
}

/* ---- telemetry ----------------------------------------------------------------- */

void trigger_telemetry(const trigger_state_t *s, const trigger_params_t *p,
                       trigger_telemetry_t *t)
{
    const trigger_peak_t *pk = &s->peak;
    double peak = py_max(pk->held_peak_mps2, pk->sat_floor_mps2);
    bool entered = s->entry_tick >= 0;
    double filtered = s->filter.filtered_mps2;
    t->tick = s->tick;
    t->mode = s->mode;
    t->deploy = s->mode == TRIGGER_MODE_DEPLOY_COMMANDED;
    t->deploy_reason = s->deploy_reason;
    t->inhibited = s->inhibited;
    t->raw_mps2 = s->quality.raw_mps2;
    t->filtered_mps2 = filtered;
    t->peak_mps2 = peak;
    t->peak_tick = pk->peak_tick;
    t->ratio = peak > 0.0 ? filtered / peak : 0.0;
    t->threshold_mps2 = p->deploy_threshold_factor * peak;
    t->vote_count = popcount(s->logic.vote_bits);
    t->fall_count = s->logic.fall_count;
    t->onset_count = s->logic.onset_count;
    t->channels_in_service = 0;
    for (int32_t i = 0; i < TRIGGER_N_CHANNELS; i++) {
        t->channel_health[i] = s->channels.health[i];
        t->channels_in_service += s->channels.in_service[i] ? 1 : 0;
    }
    t->invalid_samples = s->quality.invalid_samples;
    t->saturated_samples = s->quality.saturated_samples;
    t->spikes_rejected = pk->spikes_rejected;
    t->frames_rejected = s->frames_rejected;
    t->ticks_since_entry = entered ? s->tick - s->entry_tick : -1;
    t->peak_ticks_after_entry = entered ? pk->peak_tick - s->entry_tick : -1;
    t->peak_velocity_loss_mps = pk->peak_velocity_loss_mps;
    t->faults = s->faults;
}

uint32_t trigger_fault_bit(int32_t event) { return fault_of(event); }

int32_t trigger_sizeof(int32_t which)
{
    switch (which) {
    case 0:
        return (int32_t)sizeof(trigger_state_t);
    case 1:
        return (int32_t)sizeof(trigger_params_t);
    case 2:
        return (int32_t)sizeof(trigger_inputs_t);
    case 3:
        return (int32_t)sizeof(trigger_outputs_t);
    case 4:
        return (int32_t)sizeof(trigger_command_t);
    case 5:
        return (int32_t)sizeof(trigger_response_t);
    case 6:
        return (int32_t)sizeof(trigger_telemetry_t);
    default:
        return -1;
    }
}

/* ---- the flat interface -------------------------------------------------------- */

void trigger_params_from_values(const double v[TRIGGER_N_PARAMS_VALUES], trigger_params_t *p)
{
    p->sample_rate_hz = v[0];
    p->sample_period_s = v[1];
    p->n_channels = (int32_t)v[2];
    p->valid_min_mps2 = v[3];
    p->valid_max_mps2 = v[4];
    p->stuck_ticks = (int64_t)v[5];
    p->disagree_abs_mps2 = v[6];
    p->disagree_fraction = v[7];
    p->disagree_ticks = (int64_t)v[8];
    p->filter_kind = (int32_t)v[9];
    p->filter_length = (int32_t)v[10];
    p->filter_alpha = v[11];
    p->onset_threshold_mps2 = v[12];
    p->onset_ticks = (int64_t)v[13];
    p->peak_persistence_ticks = (int64_t)v[14];
    p->peak_hysteresis_fraction = v[15];
    p->peak_confirm_ticks = (int64_t)v[16];
    p->min_peak_mps2 = v[17];
    p->rise_margin_fraction = v[18];
    p->deploy_ratio = v[19];
    p->aoa_bias = v[20];
    p->deploy_threshold_factor = v[21];
    p->deploy_vote_m = (int32_t)v[22];
    p->deploy_vote_n = (int32_t)v[23];
    p->backup_delay_ticks = (int64_t)v[24];
    p->backup_kind = (int32_t)v[25];
    p->backup_after_peak_ticks = (int64_t)v[26];
    p->backup_velocity_loss_mps = v[27];
    p->arm_timeout_ticks = (int64_t)v[28];
    p->peak_window_min_ticks = (int64_t)v[29];
    p->peak_window_max_ticks = (int64_t)v[30];
    p->peak_velocity_loss_min_mps = v[31];
    p->peak_velocity_loss_max_mps = v[32];
}

int32_t trigger_step_values(trigger_state_t *state, const trigger_params_t *params,
                            int64_t tick, double a0, double a1, double a2, uint32_t flags,
                            int64_t out[4])
{
    trigger_inputs_t in;
    trigger_outputs_t o;
    in.tick = tick;
    in.accel_mps2[0] = a0;
    in.accel_mps2[1] = a1;
    in.accel_mps2[2] = a2;
    for (int32_t i = 0; i < TRIGGER_N_CHANNELS; i++) {
        in.valid[i] = (flags & TRIGGER_FLAG_VALID(i)) != 0u;
        in.saturated[i] = (flags & TRIGGER_FLAG_SATURATED(i)) != 0u;
    }
    int32_t status = trigger_step(state, &in, params, &o);
    out[0] = o.deploy ? 1 : 0;
    out[1] = o.deploy_reason;
    out[2] = o.mode;
    out[3] = (int64_t)o.events;
    return status;
}

int32_t trigger_command_values(trigger_state_t *state, const trigger_params_t *params,
                               int64_t tick, int32_t command, int64_t out[4])
{
    trigger_command_t c;
    trigger_response_t r;
    c.tick = tick;
    c.command = command;
    int32_t status = trigger_command(state, &c, params, &r);
    out[0] = r.command;
    out[1] = r.accepted ? 1 : 0;
    out[2] = r.result;
    out[3] = (int64_t)r.events;
    return status;
}

void trigger_telemetry_values(const trigger_state_t *state, const trigger_params_t *params,
                              double out[TRIGGER_N_TELEMETRY_VALUES])
{
    trigger_telemetry_t t;
    trigger_telemetry(state, params, &t);
    out[0] = (double)t.tick;
    out[1] = t.mode;
    out[2] = t.deploy ? 1.0 : 0.0;
    out[3] = t.deploy_reason;
    out[4] = t.inhibited ? 1.0 : 0.0;
    out[5] = t.raw_mps2;
    out[6] = t.filtered_mps2;
    out[7] = t.peak_mps2;
    out[8] = (double)t.peak_tick;
    out[9] = t.ratio;
    out[10] = t.threshold_mps2;
    out[11] = t.vote_count;
    out[12] = (double)t.fall_count;
    out[13] = (double)t.onset_count;
    out[14] = t.channel_health[0];
    out[15] = t.channel_health[1];
    out[16] = t.channel_health[2];
    out[17] = t.channels_in_service;
    out[18] = (double)t.invalid_samples;
    out[19] = (double)t.saturated_samples;
    out[20] = (double)t.spikes_rejected;
    out[21] = (double)t.frames_rejected;
    out[22] = (double)t.ticks_since_entry;
    out[23] = (double)t.peak_ticks_after_entry;
    out[24] = t.peak_velocity_loss_mps;
    out[25] = (double)t.faults;
}

int32_t trigger_mode(const trigger_state_t *state) { return state->mode; }

int64_t trigger_deploy_tick(const trigger_state_t *state) { return state->deploy_tick; }
