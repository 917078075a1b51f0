/* The board's hardware: regulator, pressure monitor, stepper, encoder, clamp, timers. */
#ifndef VELG_HW_H
#define VELG_HW_H

#include <stdint.h>

#define PRESSURE_NO_SIGNAL (-1) /* monitor below 0.8 V: sensor unplugged or unpowered */
#define PRESSURE_SATURATED (-2) /* ADC at full scale: the conversion is not valid */

struct lock_stat {
    int32_t position_steps; /* step counter: relative to power-up until homed */
    int32_t encoder_steps;
    int32_t target_steps;
    uint8_t flags;
};

void hw_init(void);
void hw_poll(void); /* from the main loop: runs the 1 ms housekeeping when a tick is due */
uint8_t hw_tick_pending(void);
void hw_contact(void); /* a readable frame arrived (the device watchdog) */

void hw_set_cap(uint16_t counts);
uint16_t hw_cap(void);
uint8_t hw_capped(void);
void hw_set_setpoint(uint16_t counts);
int16_t hw_pressure_counts(void);
uint8_t hw_regulator_test(void);

void hw_home(void);
uint8_t hw_move(uint32_t steps); /* 0: refused (not homed, clamp closed, out of travel) */
void hw_clamp(uint8_t closed);
void hw_stat(struct lock_stat *s);
uint8_t hw_lock_test(void);

#endif
