/* Pin map of the VELG controller board (ATmega328P at 16 MHz, Arduino Uno pin names).
 * firmware/README.md has the wiring table; the simavr harness drives the same pins. */
#ifndef VELG_BOARD_H
#define VELG_BOARD_H

#include <avr/io.h>

/* Regulator setpoint: OC1A (PB1, D9), 12-bit fast PWM (ICR1 = 4095, 3.9 kHz), RC-filtered
 * to the regulator's 0-10 V input stage. */
#define REG_PWM_DDR DDRB
#define REG_PWM_BIT PB1
/* Regulator monitor 1-5 V through ADC0 (PC0, A0), AVcc reference. */
#define REG_ADC_CHANNEL 0
/* Stepper driver (TMC2209-type): STEP PD2 (D2), DIR PD3 (D3), EN PD4 (D4, active low). */
#define STEP_PORT PORTD
#define STEP_DDR DDRD
#define STEP_BIT PD2
#define DIR_BIT PD3
#define EN_BIT PD4
/* Home switch PD5 (D5), to ground at 0 mm (active low, internal pull-up). */
#define HOME_PIN PIND
#define HOME_BIT PD5
/* Clamp solenoid driver PD6 (D6, high = close); engage sensor PD7 (D7, low = engaged,
 * internal pull-up). */
#define CLAMP_BIT PD6
#define CLAMP_SENSE_BIT PD7
/* Stall (driver DIAG, active high) PB0 (D8). */
#define STALL_PIN PINB
#define STALL_BIT PB0
/* Quadrature encoder A PC2 (A2), B PC3 (A3): pin-change interrupts PCINT10/11. */
#define ENC_PIN PINC
#define ENC_A_BIT PC2
#define ENC_B_BIT PC3

#endif
