/*
 * chute trigger: the peak-hold parachute deployment trigger in C99.
 *
 * This header is the contract. It is the C twin of the Python reference
 * (flightsw/trigger.py and flightsw/parameters.py) and is proven bit-equal to it
 * by tests/differential (docs/flight_software.md, "The trigger in C").
 *
 *   trigger_init(&state, &params);                              power-on, safe
 *   trigger_command(&state, &command, &params, &response);      a ground command
 *   trigger_step(&state, &inputs, &params, &outputs);           once per sample tick
 *   trigger_telemetry(&state, &params, &frame);                 the telemetry frame
 *
 * Rules the implementation keeps: no dynamic memory, no recursion, no global
 * mutable state (every call is reentrant over its own state), fixed-width types,
 * every loop bounded by a compile-time constant (at most TRIGGER_RING_LEN), and no
 * library beyond <math.h> (fabs, isfinite, exp), <stdint.h>, <stdbool.h> and
 * <string.h> (memcpy, memset). The integer codes (modes, reasons, events, faults,
 * channel health, commands, results) are the reference's, and must stay so:
 * ids are append-only there and here.
 *
 * The caller owns every structure. Parameters come from trigger_params_compile
 * (validated against the parameter table) or from the reference's build_params;
 * trigger_step and trigger_command assume valid parameters.
 */
#ifndef CHUTE_TRIGGER_H
#define CHUTE_TRIGGER_H

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define TRIGGER_ABI_VERSION 1

/* Fixed sizes (flightsw/parameters.py: FILTER_MAX, PERSISTENCE_MAX, VOTE_MAX). */
#define TRIGGER_N_CHANNELS 3
#define TRIGGER_RING_LEN 16
#define TRIGGER_FILTER_MAX 9
#define TRIGGER_PERSISTENCE_MAX 16
#define TRIGGER_VOTE_MAX 16

/* Mode (flightsw.trigger.Mode). */
enum {
    TRIGGER_MODE_SAFE = 0,
    TRIGGER_MODE_ARMED = 1,
    TRIGGER_MODE_ENTRY_DETECTED = 2,
    TRIGGER_MODE_PEAK_PASSED = 3,
    TRIGGER_MODE_DEPLOY_COMMANDED = 4
};

/* Why the deploy was commanded (flightsw.trigger.DeployReason). */
enum {
    TRIGGER_REASON_NONE = 0,
    TRIGGER_REASON_RATIO = 1,
    TRIGGER_REASON_BACKUP_TIMER = 2,
    TRIGGER_REASON_ARM_TIMEOUT = 3,
    TRIGGER_REASON_FORCED = 4,
    TRIGGER_REASON_BACKUP_VELOCITY = 5
};

/* Event ids (flightsw.trigger.EventId); an event of a tick is bit (1 << id). */
enum {
    TRIGGER_EV_ARMED = 1,
    TRIGGER_EV_DISARMED = 2,
    TRIGGER_EV_ENTRY_DETECTED = 3,
    TRIGGER_EV_PEAK_PASSED = 4,
    TRIGGER_EV_DEPLOY_RATIO = 5,
    TRIGGER_EV_DEPLOY_BACKUP_TIMER = 6,
    TRIGGER_EV_DEPLOY_ARM_TIMEOUT = 7,
    TRIGGER_EV_DEPLOY_FORCED = 8,
    TRIGGER_EV_CHANNEL_VOTED_OUT = 9,
    TRIGGER_EV_CHANNEL_STALE = 10,
    TRIGGER_EV_CHANNEL_RECOVERED = 11,
    TRIGGER_EV_CHANNEL_PAIR_DISAGREE = 12,
    TRIGGER_EV_DATA_INVALID = 13,
    TRIGGER_EV_DATA_RESUMED = 14,
    TRIGGER_EV_SATURATION_START = 15,
    TRIGGER_EV_SATURATION_END = 16,
    TRIGGER_EV_SPIKE_REJECTED = 17,
    TRIGGER_EV_SIGN_FAULT = 18,
    TRIGGER_EV_PEAK_OUTSIDE_TIME_WINDOW = 19,
    TRIGGER_EV_PEAK_OUTSIDE_VELOCITY_WINDOW = 20,
    TRIGGER_EV_LATE_ARM_NO_RISE = 21,
    TRIGGER_EV_PEAK_IMPLAUSIBLE = 22,
    TRIGGER_EV_PEAK_FROM_SATURATION = 23,
    TRIGGER_EV_INHIBITED = 24,
    TRIGGER_EV_INHIBIT_RELEASED = 25,
    TRIGGER_EV_COMMAND_REJECTED = 26,
    TRIGGER_EV_FRAME_OUT_OF_ORDER = 27,
    TRIGGER_EV_DEPLOY_BACKUP_VELOCITY = 28,
    TRIGGER_EV_COUNT = 29
};

/* Latched faults (flightsw.trigger.Fault): bit (1 << fault) of state.faults. */
enum {
    TRIGGER_FAULT_SIGN = 0,
    TRIGGER_FAULT_TIME_WINDOW = 1,
    TRIGGER_FAULT_VELOCITY_WINDOW = 2,
    TRIGGER_FAULT_NO_RISE = 3,
    TRIGGER_FAULT_PEAK_IMPLAUSIBLE = 4,
    TRIGGER_FAULT_SATURATED_PEAK = 5,
    TRIGGER_FAULT_PAIR_DISAGREE = 6,
    TRIGGER_FAULT_VOTED_OUT = 7,
    TRIGGER_FAULT_STALE = 8,
    TRIGGER_FAULT_INVALID_DATA = 9,
    TRIGGER_FAULT_SATURATION = 10,
    TRIGGER_FAULT_SPIKE = 11
};

/* Per-channel health in telemetry (flightsw.trigger.ChannelHealth). */
enum {
    TRIGGER_HEALTH_OK = 0,
    TRIGGER_HEALTH_INVALID = 1,
    TRIGGER_HEALTH_SATURATED = 2,
    TRIGGER_HEALTH_STALE = 3,
    TRIGGER_HEALTH_VOTED_OUT = 4,
    TRIGGER_HEALTH_UNUSED = 5
};

/* Ground commands and their results (flightsw.trigger.CommandId, CommandResult). */
enum {
    TRIGGER_CMD_ARM = 1,
    TRIGGER_CMD_DISARM = 2,
    TRIGGER_CMD_FORCE_DEPLOY = 3,
    TRIGGER_CMD_INHIBIT = 4,
    TRIGGER_CMD_RELEASE_INHIBIT = 5
};
enum {
    TRIGGER_RESULT_ACCEPTED = 0,
    TRIGGER_RESULT_REJECTED_MODE = 1,
    TRIGGER_RESULT_REJECTED_INHIBITED = 2,
    TRIGGER_RESULT_REJECTED_UNKNOWN = 3,
    TRIGGER_RESULT_REJECTED_NO_CHANGE = 4
};

/* Filter and backup kinds (flightsw.parameters.FilterKind, BackupKind). */
enum {
    TRIGGER_FILTER_NONE = 0,
    TRIGGER_FILTER_BOXCAR = 1,
    TRIGGER_FILTER_FIRST_ORDER = 2,
    TRIGGER_FILTER_MEDIAN = 3
};
enum {
    TRIGGER_BACKUP_ENTRY_TIMER = 0,
    TRIGGER_BACKUP_PEAK_TIMER = 1,
    TRIGGER_BACKUP_SENSED_VELOCITY = 2
};

/* Return codes of trigger_step, trigger_command and trigger_params_compile. */
enum {
    TRIGGER_OK = 0,
    /* a transition outside the table: never expected; the state is left unchanged */
    TRIGGER_ERR_TRANSITION = -1,
    /* trigger_params_compile: a value outside its allowed range or a failed cross-check */
    TRIGGER_ERR_PARAMS = -2
};

/* The compiled parameters (flightsw.parameters.Params, same fields and order):
 * durations as whole sample ticks, derived constants precomputed. */
typedef struct {
    double sample_rate_hz;
    double sample_period_s;
    int32_t n_channels;
    double valid_min_mps2;
    double valid_max_mps2;
    int64_t stuck_ticks;
    double disagree_abs_mps2;
    double disagree_fraction;
    int64_t disagree_ticks;
    int32_t filter_kind;
    int32_t filter_length;
    double filter_alpha;
    double onset_threshold_mps2;
    int64_t onset_ticks;
    int64_t peak_persistence_ticks;
    double peak_hysteresis_fraction;
    int64_t peak_confirm_ticks;
    double min_peak_mps2;
    double rise_margin_fraction;
    double deploy_ratio;
    double aoa_bias;
    double deploy_threshold_factor;
    int32_t deploy_vote_m;
    int32_t deploy_vote_n;
    int64_t backup_delay_ticks;
    int32_t backup_kind;
    int64_t backup_after_peak_ticks;
    double backup_velocity_loss_mps;
    int64_t arm_timeout_ticks;
    int64_t peak_window_min_ticks;
    int64_t peak_window_max_ticks;
    double peak_velocity_loss_min_mps;
    double peak_velocity_loss_max_mps;
} trigger_params_t;

/* One sample tick: up to three axial channels, m/s^2, positive decelerating. */
typedef struct {
    int64_t tick;                          /* sample index; must increase */
    double accel_mps2[TRIGGER_N_CHANNELS];
    bool valid[TRIGGER_N_CHANNELS];        /* the sensor's own validity flag */
    bool saturated[TRIGGER_N_CHANNELS];    /* the sensor reports full scale */
} trigger_inputs_t;

/* What one step commands and reports. */
typedef struct {
    bool deploy;
    int32_t deploy_reason;
    int32_t mode;
    uint64_t events;                       /* bit (1 << event id) per event raised */
} trigger_outputs_t;

typedef struct {
    int64_t tick;                          /* time of the command */
    int32_t command;                       /* a TRIGGER_CMD_* code (others are rejected) */
} trigger_command_t;

typedef struct {
    int32_t command;
    bool accepted;
    int32_t result;                        /* a TRIGGER_RESULT_* code */
    uint64_t events;
} trigger_response_t;

/* The state, one record per stage (flightsw.trigger.State and its records). */
typedef struct {
    double last_mps2[TRIGGER_N_CHANNELS];
    int64_t same_ticks[TRIGGER_N_CHANNELS];
    int64_t disagree_ticks[TRIGGER_N_CHANNELS];
    bool in_service[TRIGGER_N_CHANNELS];
    bool stale[TRIGGER_N_CHANNELS];
    int32_t health[TRIGGER_N_CHANNELS];
    int64_t invalid_count[TRIGGER_N_CHANNELS];
    int64_t pair_disagree_ticks;
} trigger_channels_t;

typedef struct {
    double raw_mps2;
    bool sample_ok;
    bool saturated;
    int64_t last_ok_tick;
    int64_t last_data_tick;
    int64_t invalid_samples;
    int64_t saturated_samples;
} trigger_quality_t;

typedef struct {
    double filtered_mps2;
    double buf[TRIGGER_RING_LEN];
    int64_t pos;
    int64_t count;
} trigger_filter_t;

typedef struct {
    double buf[TRIGGER_RING_LEN];
    int64_t pos;
    int64_t count;
    double held_peak_mps2;
    int64_t peak_tick;
    double sat_floor_mps2;
    int64_t sat_run;
    double sat_run_min_mps2;
    double entry_level_mps2;
    bool rise_seen;
    int64_t excursion_count;
    double velocity_loss_mps;
    double peak_velocity_loss_mps;
    int64_t spikes_rejected;
} trigger_peak_t;

typedef struct {
    int64_t onset_count;
    int64_t sign_count;
    int64_t fall_count;
    uint32_t vote_bits;
} trigger_logic_t;

typedef struct {
    int32_t mode;
    int64_t tick;
    bool inhibited;
    int32_t deploy_reason;
    int64_t deploy_tick;
    int64_t arm_tick;
    int64_t entry_tick;
    uint32_t faults;
    int64_t frames_rejected;
    trigger_channels_t channels;
    trigger_quality_t quality;
    trigger_filter_t filter;
    trigger_peak_t peak;
    trigger_logic_t logic;
} trigger_state_t;

/* The telemetry frame (flightsw.trigger.Telemetry, same fields and order). */
typedef struct {
    int64_t tick;
    int32_t mode;
    bool deploy;
    int32_t deploy_reason;
    bool inhibited;
    double raw_mps2;
    double filtered_mps2;
    double peak_mps2;
    int64_t peak_tick;
    double ratio;
    double threshold_mps2;
    int32_t vote_count;
    int64_t fall_count;
    int64_t onset_count;
    int32_t channel_health[TRIGGER_N_CHANNELS];
    int32_t channels_in_service;
    int64_t invalid_samples;
    int64_t saturated_samples;
    int64_t spikes_rejected;
    int64_t frames_rejected;
    int64_t ticks_since_entry;
    int64_t peak_ticks_after_entry;
    double peak_velocity_loss_mps;
    uint32_t faults;
} trigger_telemetry_t;

/* The power-on state: safe, nothing held. */
void trigger_init(trigger_state_t *state, const trigger_params_t *params);

/* Advance by one sample tick: the six stages in order. A frame whose tick does not
 * increase is ignored (counted, FRAME_OUT_OF_ORDER). Returns TRIGGER_OK. */
int32_t trigger_step(trigger_state_t *state, const trigger_inputs_t *inputs,
                     const trigger_params_t *params, trigger_outputs_t *outputs);

/* Apply a ground command: accept or reject (COMMAND_REJECTED), never fail. */
int32_t trigger_command(trigger_state_t *state, const trigger_command_t *command,
                        const trigger_params_t *params, trigger_response_t *response);

/* The telemetry frame of a state. */
void trigger_telemetry(const trigger_state_t *state, const trigger_params_t *params,
                       trigger_telemetry_t *frame);

/* The parameter table (flightsw.parameters.PARAMETERS): raw values in table order
 * (number 1 first; choices as their index), validated and compiled. */
#define TRIGGER_N_PARAMETERS 32
typedef struct {
    int32_t number;
    const char *param_id;                  /* at most 16 characters (MAVLink param_id) */
    double minimum;
    double maximum;
    double default_value;
    bool open_minimum;
    bool open_maximum;
    bool whole;                            /* an integer or a choice index */
} trigger_parameter_t;

extern const trigger_parameter_t TRIGGER_PARAMETERS[TRIGGER_N_PARAMETERS];

/* Validate raw values (TRIGGER_PARAMETERS order) and compile them. Returns TRIGGER_OK,
 * or TRIGGER_ERR_PARAMS with bit i of *bad set for each failing row i (a cross-check
 * sets the bits of every parameter in it); *params is written only on success. */
int32_t trigger_params_compile(const double raw[TRIGGER_N_PARAMETERS],
                               trigger_params_t *params, uint64_t *bad);

/* ---- the flat interface: for a host that passes scalars and arrays, not these
 * structures (a ctypes or numba caller, a test harness). Each is one call of the
 * structured function above. */

/* Values of trigger_params_t in its field order (the reference's Params order). */
#define TRIGGER_N_PARAMS_VALUES 33
void trigger_params_from_values(const double values[TRIGGER_N_PARAMS_VALUES],
                                trigger_params_t *params);

/* Bits of trigger_step_values' flags: channel i valid is bit i, saturated bit 3 + i. */
#define TRIGGER_FLAG_VALID(i) (1u << (i))
#define TRIGGER_FLAG_SATURATED(i) (1u << (3 + (i)))

/* trigger_step; out = {deploy, deploy_reason, mode, events}. */
int32_t trigger_step_values(trigger_state_t *state, const trigger_params_t *params,
                            int64_t tick, double a0, double a1, double a2, uint32_t flags,
                            int64_t out[4]);

/* trigger_command; out = {command, accepted, result, events}. */
int32_t trigger_command_values(trigger_state_t *state, const trigger_params_t *params,
                               int64_t tick, int32_t command, int64_t out[4]);

/* The telemetry frame's fields in trigger_telemetry_t order, channel_health as three
 * values (every integer field is exact in a double: ticks stay below 2^53). */
#define TRIGGER_N_TELEMETRY_VALUES 26
void trigger_telemetry_values(const trigger_state_t *state, const trigger_params_t *params,
                              double out[TRIGGER_N_TELEMETRY_VALUES]);

/* The state's mode and deploy tick (-1: none), for a host that does not bind the state. */
int32_t trigger_mode(const trigger_state_t *state);
int64_t trigger_deploy_tick(const trigger_state_t *state);

/* The fault bit an event latches (0: none), or 0 for an id outside the table. */
uint32_t trigger_fault_bit(int32_t event);

/* Sizes, for a host that binds the structures (ctypes): which = 0 state, 1 params,
 * 2 inputs, 3 outputs, 4 command, 5 response, 6 telemetry. */
int32_t trigger_sizeof(int32_t which);

#ifdef __cplusplus
}
#endif

#endif /* CHUTE_TRIGGER_H */
