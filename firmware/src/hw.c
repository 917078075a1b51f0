/* The board's hardware (board.h has the pins): Timer0 1 kHz tick, Timer1 12-bit PWM to
 * the regulator, ADC0 on its 1-5 V monitor, Timer2 STEP/DIR generator, a x4 quadrature
 * decoder on pin-change interrupts, the clamp and its sensor, and the self-test, which
 * can only infer faults from these sensors. */
#include "hw.h"

#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "board.h"
#include "velg_protocol.h"

#define STEP_ISR_DIVIDER 2 /* Timer2 at 9615 Hz; a STEP pulse is two ISRs: 4808 steps/s */
#define HOMING_DIVIDER 2   /* homing at half the speed: 30 mm/s */
#define HOMING_MAX_STEPS ((int32_t)VELG_TRAVEL_STEPS + 10L * VELG_STEPS_PER_MM)
#define CLAMP_TIMEOUT_MS 300 /* the engage sensor must agree within this */
#define TRACK_SETTLE_MS 1000 /* after a setpoint change, before tracking is judged */
#define TRACK_FAULT_MS 500   /* an error held this long sets a self-test bit */
#define TRACK_BAND_COUNTS 41 /* 5 kPa, or a tenth of the setpoint if larger */
#define STEPS_MISMATCH 40    /* 0.5 mm between encoder and step counter */
#define ADC_SAMPLES 4        /* summed: 0..4092 */
#define ADC_FULL (ADC_SAMPLES * 1023)
#define AVCC_MV 5000L
#define MONITOR_ZERO_MV 1000L /* 1 V = 0 kPa, 5 V = full scale */
#define NO_SIGNAL_MV 800L

static volatile uint32_t now_ms;
static volatile uint8_t tick_pending;
static uint32_t last_contact_ms;
static uint8_t watchdog_vented;
static uint16_t cap_counts, setpoint_counts;
static uint8_t capped;
static uint32_t setpoint_t_ms;
static uint16_t adc_sum, adc_acc;
static uint8_t adc_n;
static uint16_t leak_ms, valve_ms;
static volatile int32_t position_steps, target_steps, encoder_steps;
static volatile int32_t homing_steps;
static volatile uint8_t homing, homed, stalled;
static uint8_t clamp_cmd, clamp_failed;
static uint32_t clamp_changed_ms;

static uint32_t millis(void) {
    uint32_t t;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { t = now_ms; }
    return t;
}

ISR(TIMER0_COMPA_vect) {
    now_ms++;
    tick_pending = 1;
}

static void stepper_stop(void) {
    TIMSK2 &= (uint8_t)~_BV(OCIE2A);
    STEP_PORT &= (uint8_t)~_BV(STEP_BIT);
}

static void stepper_start(void) {
    STEP_PORT &= (uint8_t)~_BV(EN_BIT); /* driver on; it stays on to hold the carriage */
    TIMSK2 |= _BV(OCIE2A);
}

static void step_pulse(int8_t dir) {
    if (dir > 0) STEP_PORT |= _BV(DIR_BIT);
    else STEP_PORT &= (uint8_t)~_BV(DIR_BIT);
    STEP_PORT |= _BV(STEP_BIT); /* ended by the next ISR */
    position_steps += dir;
}

static void stepper_abort(void) { /* a stall: stop where we are, latch the flag */
    stalled = 1;
    homing = 0;
    target_steps = position_steps;
    stepper_stop();
}

ISR(TIMER2_COMPA_vect) {
    static uint8_t divider;
    if (STEP_PORT & _BV(STEP_BIT)) {
        STEP_PORT &= (uint8_t)~_BV(STEP_BIT);
        return;
    }
    if (STALL_PIN & _BV(STALL_BIT)) return stepper_abort();
    if (homing) {
        if (!(HOME_PIN & _BV(HOME_BIT))) { /* on the switch: this is 0 */
            position_steps = target_steps = encoder_steps = 0;
            homing = 0;
            homed = 1;
            return stepper_stop();
        }
        if (++divider < HOMING_DIVIDER) return;
        divider = 0;
        if (++homing_steps > HOMING_MAX_STEPS) return stepper_abort(); /* no switch */
        return step_pulse(-1);
    }
    if (position_steps == target_steps) return stepper_stop();
    step_pulse(target_steps > position_steps ? 1 : -1);
}

ISR(PCINT1_vect) { /* x4 quadrature: A is bit 0, B bit 1 of (PINC >> ENC_A_BIT) */
    static const int8_t table[16] = {0, 1, -1, 0, -1, 0, 0, 1, 1, 0, 0, -1, 0, -1, 1, 0};
    static uint8_t last;
    uint8_t ab = (uint8_t)((ENC_PIN >> ENC_A_BIT) & 3);
    encoder_steps += table[(uint8_t)(last << 2 | ab)];
    last = ab;
}

static uint16_t adc_read_blocking(void) {
    ADCSRA |= _BV(ADSC);
    while (ADCSRA & _BV(ADSC)) {
    }
    return ADC;
}

void hw_init(void) {
    /* Safe state before anything else: no pressure, clamp open, stepper disabled. */
    DDRB = _BV(REG_PWM_BIT);
    PORTB = 0; /* the stall input has no pull-up: the driver drives it */
    DDRD = _BV(STEP_BIT) | _BV(DIR_BIT) | _BV(EN_BIT) | _BV(CLAMP_BIT);
    PORTD = _BV(EN_BIT) | _BV(HOME_BIT) | _BV(CLAMP_SENSE_BIT); /* EN high: off; pull-ups */
    DDRC = 0;
    PORTC = _BV(ENC_A_BIT) | _BV(ENC_B_BIT);
    TCCR1A = _BV(COM1A1) | _BV(WGM11); /* fast PWM, TOP = ICR1 */
    TCCR1B = _BV(WGM13) | _BV(WGM12) | _BV(CS10);
    ICR1 = VELG_ADC_COUNTS;
    OCR1A = 0;
    TCCR0A = _BV(WGM01); /* CTC, 16 MHz / 64 / 250 = 1 kHz */
    TCCR0B = _BV(CS01) | _BV(CS00);
    OCR0A = 249;
    TIMSK0 = _BV(OCIE0A);
    TCCR2A = _BV(WGM21); /* CTC, 16 MHz / 64 / 26 = 9615 Hz; interrupt only while moving */
    TCCR2B = _BV(CS22);
    OCR2A = 25;
    PCMSK1 = _BV(PCINT10) | _BV(PCINT11);
    PCICR = _BV(PCIE1);
    ADMUX = _BV(REFS0) | REG_ADC_CHANNEL; /* AVcc reference */
    ADCSRA = _BV(ADEN) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0); /* 125 kHz */
    for (uint8_t i = 0; i < ADC_SAMPLES; i++) adc_sum += adc_read_blocking();
    ADCSRA |= _BV(ADSC);
}

uint8_t hw_tick_pending(void) { return tick_pending; }

void hw_contact(void) {
    last_contact_ms = millis();
    watchdog_vented = 0;
}

void hw_set_cap(uint16_t counts) {
    cap_counts = counts;
    capped = 1;
    if (setpoint_counts > counts) hw_set_setpoint(counts); /* a lower cap lowers it now */
}

uint16_t hw_cap(void) { return cap_counts; }
uint8_t hw_capped(void) { return capped; }

void hw_set_setpoint(uint16_t counts) {
    if (counts > cap_counts) counts = cap_counts; /* the cap holds whoever calls */
    if (counts != setpoint_counts) setpoint_t_ms = millis();
    setpoint_counts = counts;
    OCR1A = counts;
}

int16_t hw_pressure_counts(void) {
    int32_t num = (int32_t)adc_sum * AVCC_MV - MONITOR_ZERO_MV * 4096; /* mV x 4096 */
    if ((int32_t)adc_sum * AVCC_MV < NO_SIGNAL_MV * 4096) return PRESSURE_NO_SIGNAL;
    if (adc_sum >= ADC_FULL) return PRESSURE_SATURATED;
    if (num < 0) return 0;
    int32_t scaled = num + num * 19 / 800; /* x 4095 / 4000: 4 V span to 4095 counts */
    int32_t counts = (scaled + 2048) / 4096;
    return (int16_t)(counts > VELG_ADC_COUNTS ? VELG_ADC_COUNTS : counts);
}

static void track(uint32_t now) { /* the regulator's self-test, from the monitor */
    int16_t p = hw_pressure_counts();
    if (p < 0 || now - setpoint_t_ms < TRACK_SETTLE_MS) {
        leak_ms = valve_ms = 0;
        return;
    }
    int16_t band = (int16_t)setpoint_counts / 10;
    if (band < TRACK_BAND_COUNTS) band = TRACK_BAND_COUNTS;
    int16_t error = p - (int16_t)setpoint_counts;
    leak_ms = error < -band ? (leak_ms < 60000 ? leak_ms + 1 : leak_ms) : 0;
    valve_ms = error > band ? (valve_ms < 60000 ? valve_ms + 1 : valve_ms) : 0;
}

uint8_t hw_regulator_test(void) {
    int16_t p = hw_pressure_counts();
    return (uint8_t)((leak_ms >= TRACK_FAULT_MS ? VELG_REG_LEAK : 0) |
                     (valve_ms >= TRACK_FAULT_MS ? VELG_REG_VALVE : 0) |
                     (p < 0 ? VELG_REG_SENSOR : 0));
}

static uint8_t clamp_engaged(void) { return !(PIND & _BV(CLAMP_SENSE_BIT)); }

void hw_poll(void) {
    if (!tick_pending) return;
    tick_pending = 0;
    uint32_t now = millis();
    if (!(ADCSRA & _BV(ADSC))) { /* started a tick ago: 104 us at 125 kHz */
        adc_acc += ADC;
        if (++adc_n == ADC_SAMPLES) {
            adc_sum = adc_acc;
            adc_acc = 0;
            adc_n = 0;
        }
        ADCSRA |= _BV(ADSC);
    }
    if (!watchdog_vented && now - last_contact_ms > VELG_DEVICE_WATCHDOG_MS) {
        hw_set_setpoint(0); /* the host went silent: vent */
        watchdog_vented = 1;
    }
    track(now);
    /* Live, as every self-test bit: the sensor disagrees 300 ms after the last change. */
    clamp_failed = clamp_cmd != clamp_engaged() && now - clamp_changed_ms > CLAMP_TIMEOUT_MS;
}

void hw_home(void) {
    hw_clamp(0);
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        stalled = homed = 0;
        homing_steps = 0;
        homing = 1;
    }
    stepper_start();
}

uint8_t hw_move(uint32_t steps) {
    if (!homed || homing || clamp_cmd || clamp_engaged() || steps > VELG_TRAVEL_STEPS) return 0;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        target_steps = (int32_t)steps;
        stalled = 0;
    }
    stepper_start();
    return 1;
}

void hw_clamp(uint8_t closed) {
    if (closed == clamp_cmd) return;
    clamp_cmd = closed;
    if (closed) PORTD |= _BV(CLAMP_BIT);
    else PORTD &= (uint8_t)~_BV(CLAMP_BIT);
    clamp_changed_ms = millis();
}

void hw_stat(struct lock_stat *s) {
    uint8_t moving;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        s->position_steps = position_steps;
        s->encoder_steps = encoder_steps;
        s->target_steps = target_steps;
        moving = homing || position_steps != target_steps;
    }
    uint8_t busy = clamp_cmd != clamp_engaged() && millis() - clamp_changed_ms <= CLAMP_TIMEOUT_MS;
    s->flags = (uint8_t)((homed ? VELG_FLAG_HOMED : 0) | (moving || busy ? VELG_FLAG_MOVING : 0) |
                         (clamp_engaged() ? VELG_FLAG_ENGAGED : 0) |
                         (stalled ? VELG_FLAG_STALLED : 0) | (capped ? VELG_FLAG_CAPPED : 0));
}

uint8_t hw_lock_test(void) {
    int32_t pos, enc;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        pos = position_steps;
        enc = encoder_steps;
    }
    int32_t diff = enc - pos;
    uint8_t stall = stalled || (STALL_PIN & _BV(STALL_BIT));
    return (uint8_t)((stall ? VELG_LOCK_STALL : 0) |
                     (homed && (diff > STEPS_MISMATCH || diff < -STEPS_MISMATCH) ? VELG_LOCK_STEPS : 0) |
                     (clamp_failed ? VELG_LOCK_CLAMP : 0));
}
