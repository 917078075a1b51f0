/* The plant, as mock.py models it, on the pins of firmware/src/board.h. Outputs are read
 * from pin irqs (STEP, DIR, clamp) and the regulator from OCR1A (the PWM's duty, not its
 * waveform: the RC filter's average); inputs are driven with SET_EXTERNAL so the MCU's
 * pull-ups cannot override them (simavr re-applies pull-ups on every PORT write). */
#include "plant.h"

#include <avr_adc.h>
#include <avr_extint.h>
#include <avr_ioport.h>
#include <math.h>
#include <string.h>

const char *const fault_names[FAULT_COUNT] = {
    "leak", "stuck_valve", "sensor_dropout", "sensor_nan", "stepper_stall", "missed_steps",
    "lock_failure", "comm_loss",
};

#define FULL_SCALE_KPA 500.0
#define PWM_TOP 4095.0
#define OCR1AL_ADDR 0x88 /* data-space addresses (ATmega328P datasheet) */
#define OCR1AH_ADDR 0x89
#define TCCR1A_ADDR 0x80
#define DDRB_ADDR 0x24
#define COM1A1_BIT 7
#define MONITOR_ZERO_MV 1000.0
#define MONITOR_SPAN_MV 4000.0
#define SATURATED_MV 5000 /* sensor_nan: the monitor pinned at the rail */

static int port_index(char port) { return port == 'B' ? 0 : port == 'C' ? 1 : 2; }

/* Drive input pin port:bit to level; force: raise even if the irq already holds it. */
static void drive(struct plant *p, char port, int bit, int level, int force) {
    int i = port_index(port);
    p->ext_mask[i] |= (uint8_t)(1 << bit);
    if (level) p->ext_value[i] |= (uint8_t)(1 << bit);
    else p->ext_value[i] &= (uint8_t)~(1 << bit);
    avr_ioport_external_t ext = {.name = (unsigned long)port, .mask = p->ext_mask[i],
                                 .value = p->ext_value[i]};
    avr_ioctl(p->avr, AVR_IOCTL_IOPORT_SET_EXTERNAL(port), &ext);
    avr_irq_t *irq = avr_io_getirq(p->avr, AVR_IOCTL_IOPORT_GETIRQ(port), bit);
    if (force) avr_raise_irq(irq, !level); /* pin irqs filter repeated values */
    avr_raise_irq(irq, level);
}

static void drive_encoder(struct plant *p, int force) {
    static const int gray_a[4] = {0, 1, 1, 0}, gray_b[4] = {0, 0, 1, 1};
    int32_t enc = p->carriage_steps;
    int phase = (int)(((enc % 4) + 4) % 4);
    drive(p, 'C', 2, gray_a[phase], force);
    drive(p, 'C', 3, gray_b[phase], force);
}

static void drive_switches(struct plant *p, int force) {
    drive(p, 'D', 5, p->carriage_steps > 0, force);          /* home: low at 0 */
    drive(p, 'D', 7, !p->clamp_sensed, force);               /* engaged: low */
    drive(p, 'B', 0, p->faults[F_STEPPER_STALL] != 0, force); /* DIAG: high on a stall */
}

static void on_step(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    struct plant *p = param;
    int rising = value && !p->step_level;
    p->step_level = value != 0;
    if (!rising || p->faults[F_STEPPER_STALL]) return;
    int dir = p->dir_level ? 1 : -1;
    if (p->faults[F_MISSED_STEPS]) {
        p->lost_steps += p->cfg.missed_step_fraction;
        if (p->lost_steps >= 1.0) { /* this pulse does not move the rotor */
            p->lost_steps -= 1.0;
            return;
        }
    }
    int32_t end = (int32_t)lround(p->cfg.travel_mm * p->cfg.steps_per_mm);
    int32_t next = p->carriage_steps + dir;
    if (next < 0 || next > end) return; /* a hard stop: the motor slips, nothing moves */
    p->carriage_steps = next;
    drive_encoder(p, 0);
    drive(p, 'D', 5, p->carriage_steps > 0, 0);
}

static void on_dir(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    ((struct plant *)param)->dir_level = value != 0;
}

static void on_clamp(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    struct plant *p = param;
    if ((value != 0) != p->clamp_out) {
        p->clamp_out = value != 0;
        p->clamp_change_s = p->t_s;
    }
}

void plant_init(struct plant *p, avr_t *avr, const struct plant_config *cfg) {
    memset(p, 0, sizeof *p);
    p->cfg = *cfg;
    p->avr = avr;
    p->carriage_steps = (int32_t)lround(cfg->initial_position_mm * cfg->steps_per_mm);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 2), on_step, p);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 3), on_dir, p);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 6), on_clamp, p);
    avr->vcc = avr->avcc = avr->aref = 5000; /* mV */
    plant_attach(p);
}

void plant_attach(struct plant *p) {
    /* INT0/INT1 are STEP/DIR here: simavr 1.6 polls a low "level-triggered" pin every
     * cycle, enabled or not (the simulation ran at a third of real time). */
    avr_extint_set_strict_lvl_trig(p->avr, 0, 0);
    avr_extint_set_strict_lvl_trig(p->avr, 1, 0);
    p->step_level = 0; /* every output is an input (low) after a reset */
    p->clamp_out = 0;
    drive_encoder(p, 1);
    drive_switches(p, 1);
}

double plant_target_kpa(const struct plant *p) {
    const uint8_t *d = p->avr->data;
    int pwm_on = (d[TCCR1A_ADDR] >> COM1A1_BIT & 1) && (d[DDRB_ADDR] >> 1 & 1);
    double duty = (d[OCR1AL_ADDR] | d[OCR1AH_ADDR] << 8) / PWM_TOP;
    return pwm_on ? fmin(duty, 1.0) * FULL_SCALE_KPA : 0.0;
}

static void step_regulator(struct plant *p, double dt) {
    const struct plant_config *c = &p->cfg;
    if (!p->faults[F_STUCK_VALVE]) p->valve_kpa = plant_target_kpa(p);
    double drive_kpa = fmin(p->valve_kpa, c->supply_kpa);
    double k = p->faults[F_LEAK] ? c->leak_rate_per_s : 0.0;
    double gain = 1.0 + k * c->tau_s; /* dp/dt = (drive - p)/tau - k p */
    double delta = (drive_kpa / gain - p->pressure_kpa) * (1.0 - exp(-dt * gain / c->tau_s));
    double limit = c->slew_kpa_per_s * dt;
    p->pressure_kpa += fmax(-limit, fmin(limit, delta));
    if (p->pressure_kpa < 1e-9) p->pressure_kpa = 0.0;
    uint32_t mv = (uint32_t)lround(MONITOR_ZERO_MV + p->pressure_kpa / FULL_SCALE_KPA * MONITOR_SPAN_MV);
    if (p->faults[F_SENSOR_DROPOUT]) mv = 0;
    if (p->faults[F_SENSOR_NAN]) mv = SATURATED_MV;
    avr_raise_irq(avr_io_getirq(p->avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0), mv);
}

void plant_step(struct plant *p, double dt_s) {
    p->t_s += dt_s;
    step_regulator(p, dt_s);
    int want = p->clamp_out && !p->faults[F_LOCK_FAILURE];
    if (want != p->clamp_sensed && p->t_s - p->clamp_change_s >= p->cfg.engage_time_s) {
        p->clamp_sensed = (uint8_t)want;
        drive(p, 'D', 7, !p->clamp_sensed, 0);
    }
}

int plant_set_fault(struct plant *p, const char *name, int on) {
    for (int i = 0; i < FAULT_COUNT; i++) {
        if (strcmp(name, fault_names[i]) == 0) {
            p->faults[i] = (uint8_t)(on != 0);
            drive_switches(p, 0);
            return 0;
        }
    }
    return -1;
}
