/* The plant on the firmware's pins: regulator, stepper carriage, encoder, switches. */
#ifndef VELG_SIM_PLANT_H
#define VELG_SIM_PLANT_H

#include <sim_avr.h>
#include <stdint.h>

/* The mock backend's constants (src/vel_gripper_driver/vel_gripper_driver/mock.py). */
struct plant_config {
    double tau_s, slew_kpa_per_s, supply_kpa, leak_rate_per_s, engage_time_s;
    double initial_position_mm, travel_mm, steps_per_mm, missed_step_fraction;
};

enum fault { /* the mock's MockFault names, in the same order */
    F_LEAK, F_STUCK_VALVE, F_SENSOR_DROPOUT, F_SENSOR_NAN, F_STEPPER_STALL, F_MISSED_STEPS,
    F_LOCK_FAILURE, F_COMM_LOSS, FAULT_COUNT
};
extern const char *const fault_names[FAULT_COUNT];

struct plant {
    struct plant_config cfg;
    avr_t *avr;
    uint8_t faults[FAULT_COUNT];
    double pressure_kpa, valve_kpa;
    int32_t carriage_steps; /* the carriage's true position (0 at the home switch) */
    double lost_steps;      /* missed steps, accumulated */
    uint8_t step_level, dir_level, clamp_out, clamp_sensed;
    double clamp_change_s;  /* when the clamp output last changed */
    double t_s;             /* simulated time, kept across MCU resets */
    uint8_t ext_mask[3], ext_value[3]; /* ports B, C, D: externally driven inputs */
};

void plant_init(struct plant *p, avr_t *avr, const struct plant_config *cfg);
void plant_attach(struct plant *p); /* (again after every MCU reset) */
void plant_step(struct plant *p, double dt_s);
double plant_target_kpa(const struct plant *p);
int plant_set_fault(struct plant *p, const char *name, int on);

#endif
