/* VELG firmware for the ATmega328P controller board (avr-libc).
 *
 * Speaks the VELG line protocol (src/vel_gripper_driver/README.md) on the UART at 115200
 * 8N1; protocol constants come from velg_protocol.h, generated from the host's protocol.py.
 * Frame checks run in the host's order (protocol.decode), so both reject the same lines
 * with the same code. Hardware: board.h. Timing: Timer0 1 kHz tick, Timer1 12-bit PWM
 * for the regulator, Timer2 step generator, ADC0 for the pressure monitor.
 *
 * Safety: the cap is 0 after every reset (RAM is cleared) until the host sends CAP; SETP
 * above it is refused; no frame for VELG_DEVICE_WATCHDOG_MS vents; the AVR watchdog
 * (250 ms) resets a hung main loop; every reset (power-on, brown-out, watchdog) starts
 * vented with the clamp open and the stepper disabled.
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>
#include <stdint.h>
#include <util/crc16.h>

#include "board.h"
#include "hw.h"
#include "velg_protocol.h"

#define BAUD 115200UL
#define RX_RING_BYTES 128 /* power of two */

/* The reset cause, saved before the watchdog is disabled (MCUSR must be cleared early, or
 * a watchdog reset repeats forever). */
uint8_t reset_cause __attribute__((section(".noinit")));

void early_init(void) __attribute__((naked, used, section(".init3")));
void early_init(void) {
    reset_cause = MCUSR;
    MCUSR = 0;
    wdt_disable();
}

static volatile uint8_t rx_ring[RX_RING_BYTES];
static volatile uint8_t rx_head, rx_tail;
static char line[VELG_MAX_LINE_BYTES];
static uint8_t line_len;
static uint8_t discarding; /* an over-long line: drop up to its newline */

ISR(USART_RX_vect) {
    uint8_t byte = UDR0;
    uint8_t next = (rx_head + 1) & (RX_RING_BYTES - 1);
    if (next != rx_tail) { /* full: the byte is lost, and its frame fails its CRC */
        rx_ring[rx_head] = byte;
        rx_head = next;
    }
}

static void uart_init(void) {
    UCSR0A = _BV(U2X0);
    UBRR0 = (uint16_t)((F_CPU + 4 * BAUD) / (8 * BAUD) - 1); /* 16, 2.1 % at 115200 */
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
}

static void tx_byte(char c) {
    while (!(UCSR0A & _BV(UDRE0))) {
    }
    UDR0 = (uint8_t)c;
}

/* -- replies ------------------------------------------------------------------------ */
static char reply[VELG_MAX_LINE_BYTES];
static uint8_t reply_len;

static void put_char(char c) {
    if (reply_len < VELG_MAX_LINE_BYTES - 6) reply[reply_len++] = c; /* room for *XXXX\n */
}

static void put_text(const char *s) {
    while (*s) put_char(*s++);
}

static void put_int(int32_t v) {
    char digits[11];
    uint8_t n = 0;
    uint32_t u = v < 0 ? (uint32_t)(-v) : (uint32_t)v;
    if (v < 0) put_char('-');
    do {
        digits[n++] = (char)('0' + u % 10);
        u /= 10;
    } while (u);
    while (n) put_char(digits[--n]);
}

static void reply_start(const char *seq) {
    reply_len = 0;
    put_char('<');
    put_char(seq[0]);
    put_char(seq[1]);
    put_char(' ');
}

static void reply_send(void) {
    static const char hex[] = "0123456789ABCDEF";
    uint16_t crc = 0xFFFF;
    for (uint8_t i = 0; i < reply_len; i++) crc = _crc_xmodem_update(crc, (uint8_t)reply[i]);
    reply[reply_len++] = '*';
    for (int8_t shift = 12; shift >= 0; shift -= 4) reply[reply_len++] = hex[(crc >> shift) & 15];
    reply[reply_len++] = '\n';
    for (uint8_t i = 0; i < reply_len; i++) tx_byte(reply[i]);
}

static void reply_error(const char *seq, const char *code) {
    reply_start(seq);
    put_text("ERR ");
    put_text(code);
    reply_send();
}

/* -- frames --------------------------------------------------------------------------- */
static int8_t hex_digit(char c, uint8_t upper) {
    if (c >= '0' && c <= '9') return (int8_t)(c - '0');
    if (upper && c >= 'A' && c <= 'F') return (int8_t)(c - 'A' + 10);
    if (!upper && c >= 'a' && c <= 'f') return (int8_t)(c - 'a' + 10);
    return -1;
}

/* Check one line (without its newline) as protocol.decode does; on success leave the
 * body (after "<start><seq> ", up to the '*') in line[4..*body_end) and return 0. */
static const char *check_frame(uint8_t n, uint8_t *body_end) {
    int16_t star = -1;
    for (uint8_t i = 0; i < n; i++) {
        if (line[i] < 0x20 || line[i] > 0x7E) return "FRAME";
        if (line[i] == '*') star = i;
    }
    if (star < 0 || n - star - 1 != 4) return "FRAME";
    uint16_t crc_field = 0;
    for (uint8_t i = (uint8_t)star + 1; i < n; i++) {
        int8_t d = hex_digit(line[i], 1);
        if (d < 0) return "FRAME";
        crc_field = (uint16_t)(crc_field << 4 | (uint8_t)d);
    }
    uint16_t crc = 0xFFFF;
    for (uint8_t i = 0; i < (uint8_t)star; i++) crc = _crc_xmodem_update(crc, (uint8_t)line[i]);
    if (crc != crc_field) return "CRC";
    if (star < 4 || (line[0] != '>' && line[0] != '<') || line[3] != ' ') return "FRAME";
    uint8_t no_seq = line[1] == '-' && line[2] == '-';
    if (!no_seq && (hex_digit(line[1], 0) < 0 || hex_digit(line[2], 0) < 0)) return "FRAME";
    if (star == 4 || line[4] == ' ') return "FRAME"; /* empty first word */
    if (line[0] != '>' || no_seq) return "FRAME";    /* a reply, or no sequence */
    *body_end = (uint8_t)star;
    return 0;
}

#define MAX_ARGS 2
/* Split line[4..end) on single spaces: the command index, or -1 (unknown). A word that is
 * empty or not all digits, or a wrong count, sets *bad_args. Values saturate at 2^32-1. */
static int8_t parse_words(uint8_t end, uint32_t *args, uint8_t *nargs, uint8_t *bad_args) {
    static const char *const names[] = VELG_COMMAND_NAMES;
    uint8_t i = 4, start = 4;
    while (i < end && line[i] != ' ') i++;
    int8_t cmd = -1;
    for (uint8_t c = 0; c < VELG_COMMAND_COUNT && cmd < 0; c++) {
        const char *s = names[c];
        uint8_t k = start;
        while (k < i && *s && line[k] == *s) k++, s++;
        if (k == i && !*s) cmd = (int8_t)c;
    }
    *nargs = 0;
    *bad_args = 0;
    while (i < end) { /* line[i] is a space: one more word follows */
        uint8_t w = ++i;
        uint32_t value = 0;
        while (i < end && line[i] != ' ') {
            char c = line[i++];
            if (c < '0' || c > '9') *bad_args = 1;
            else if (value > (UINT32_MAX - 9) / 10) value = UINT32_MAX;
            else value = value * 10 + (uint32_t)(c - '0');
        }
        if (i == w) *bad_args = 1;
        if (*nargs < MAX_ARGS) args[*nargs] = value;
        if (*nargs < 255) (*nargs)++;
    }
    return cmd;
}

/* -- commands --------------------------------------------------------------------------- */
static const char *execute(int8_t cmd, const uint32_t *args) {
    switch (cmd) {
    case VELG_CMD_PING:
        put_text("OK " VELG_FAMILY " " VELG_VERSION);
        return 0;
    case VELG_CMD_CAP:
        if (args[0] > VELG_HW_CAP_COUNTS) return "RANGE";
        hw_set_cap((uint16_t)args[0]);
        break;
    case VELG_CMD_SETP:
        if (!hw_capped() && args[0] > 0) return "NOCAP"; /* reset since the last CAP */
        if (args[0] > hw_cap()) return "RANGE";
        hw_set_setpoint((uint16_t)args[0]);
        break;
    case VELG_CMD_GETP: {
        int16_t counts = hw_pressure_counts();
        if (counts == PRESSURE_NO_SIGNAL) return "SENSOR";
        if (counts == PRESSURE_SATURATED) {
            put_text("OK NAN");
            return 0;
        }
        put_text("OK ");
        put_int(counts);
        return 0;
    }
    case VELG_CMD_VENT:
        hw_set_setpoint(0);
        put_text("OK");
        return 0;
    case VELG_CMD_HOME:
        hw_home();
        put_text("OK");
        return 0;
    case VELG_CMD_MOVE:
        if (!hw_move(args[0])) return "STATE";
        break;
    case VELG_CMD_CLAMP:
        if (args[0] > 1) return "ARG";
        hw_clamp((uint8_t)args[0]);
        break;
    case VELG_CMD_STAT: {
        struct lock_stat s;
        hw_stat(&s);
        put_text("OK ");
        put_int(s.position_steps);
        put_char(' ');
        put_int(s.encoder_steps);
        put_char(' ');
        put_int(s.target_steps);
        put_char(' ');
        put_int(s.flags);
        return 0;
    }
    case VELG_CMD_TEST:
        put_text("OK ");
        put_int(hw_regulator_test());
        put_char(' ');
        put_int(hw_lock_test());
        return 0;
    }
    put_text("OK "); /* the commands that echo their (parsed) argument */
    put_int((int32_t)args[0]);
    return 0;
}

static void handle_line(void) {
    static const uint8_t arg_counts[] = {
        VELG_CMD_PING_ARGS, VELG_CMD_CAP_ARGS,  VELG_CMD_SETP_ARGS, VELG_CMD_GETP_ARGS,
        VELG_CMD_VENT_ARGS, VELG_CMD_HOME_ARGS, VELG_CMD_MOVE_ARGS, VELG_CMD_CLAMP_ARGS,
        VELG_CMD_STAT_ARGS, VELG_CMD_TEST_ARGS,
    };
    uint8_t end, nargs, bad;
    uint32_t args[MAX_ARGS] = {0, 0};
    const char *error = check_frame(line_len, &end);
    if (error) {
        reply_error("--", error);
        return;
    }
    hw_contact(); /* a readable frame: the host is alive (device watchdog) */
    const char seq[2] = {line[1], line[2]};
    int8_t cmd = parse_words(end, args, &nargs, &bad);
    if (cmd < 0) error = "CMD";
    else if (bad || nargs != arg_counts[(uint8_t)cmd]) error = "ARG";
    if (error) {
        reply_error(seq, error);
        return;
    }
    reply_start(seq);
    error = execute(cmd, args);
    if (error) reply_error(seq, error);
    else reply_send();
}

static void take_byte(uint8_t byte) {
    if (byte == '\n') {
        if (!discarding) handle_line();
        discarding = 0;
        line_len = 0;
        return;
    }
    if (discarding) return;
    if (line_len == VELG_MAX_LINE_BYTES - 1) { /* with its newline it would be too long */
        reply_error("--", "LONG");
        discarding = 1;
        line_len = 0;
        return;
    }
    line[line_len++] = (char)byte;
}

int main(void) {
    hw_init(); /* outputs to their safe state first: vented, clamp open, stepper off */
    uart_init();
    wdt_enable(WDTO_250MS);
    set_sleep_mode(SLEEP_MODE_IDLE);
    sei();
    for (;;) {
        wdt_reset();
        while (rx_tail != rx_head) {
            uint8_t byte = rx_ring[rx_tail];
            rx_tail = (rx_tail + 1) & (RX_RING_BYTES - 1);
            take_byte(byte);
        }
        hw_poll();
        cli();
        if (rx_tail == rx_head && !hw_tick_pending()) {
            sleep_enable();
            sei(); /* the instruction after sei runs first: no wake-up is lost */
            sleep_cpu();
            sleep_disable();
        }
        sei();
    }
}
