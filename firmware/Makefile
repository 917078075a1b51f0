# VELG firmware (ATmega328P, avr-gcc) and its simulated board (simavr harness).
#   make            build/velg.elf, build/velg.hex (with the flash and RAM margins) and build/velg-sim
#   make flash PORT=/dev/ttyACM0   program an Uno-type board through its bootloader (avrdude)
#   make fuses      set the fuses (ISP programmer): brown-out at 2.7 V, see README.md
MCU := atmega328p
F_CPU := 16000000UL
FLASH_BYTES := 32256   # 32 KiB less Optiboot's 512 B
RAM_BYTES := 2048
PYTHON ?= python3
PROTOCOL := ../src/vel_gripper_driver/vel_gripper_driver/protocol.py
B := build
AVR_CFLAGS := -mmcu=$(MCU) -DF_CPU=$(F_CPU) -Os -std=gnu11 -Wall -Wextra -Werror \
	-ffunction-sections -fdata-sections -I$(B) -Isrc
AVR_LDFLAGS := -mmcu=$(MCU) -Wl,--gc-sections
SIM_CFLAGS := -O2 -std=gnu11 -Wall -Wextra -Werror $(shell pkg-config --cflags simavr)
SIM_LIBS := $(shell pkg-config --libs simavr) -lelf -lm
FW_SRC := src/velg.c src/hw.c
SIM_SRC := sim/velg_sim.c sim/plant.c sim/bridge.c

.PHONY: all clean flash fuses size
all: $(B)/velg.hex $(B)/velg-sim size

$(B)/velg_protocol.h: $(PROTOCOL) gen_protocol_h.py
	@mkdir -p $(B)
	$(PYTHON) gen_protocol_h.py $(PROTOCOL) >$@.tmp && mv $@.tmp $@

$(B)/velg.elf: $(FW_SRC) src/hw.h src/board.h $(B)/velg_protocol.h
	avr-gcc $(AVR_CFLAGS) $(AVR_LDFLAGS) -o $@ $(FW_SRC)

$(B)/velg.hex: $(B)/velg.elf
	avr-objcopy -O ihex -R .eeprom $< $@

$(B)/velg-sim: $(SIM_SRC) sim/plant.h sim/bridge.h
	$(CC) $(SIM_CFLAGS) -o $@ $(SIM_SRC) $(SIM_LIBS)

# Flash = .text + .data; RAM = .data + .bss + .noinit (the stack takes what is left).
size: $(B)/velg.elf
	@avr-size -A $< | awk -v flash=$(FLASH_BYTES) -v ram=$(RAM_BYTES) \
	  '$$1==".text"||$$1==".data"{f+=$$2} $$1==".data"||$$1==".bss"||$$1==".noinit"{r+=$$2} \
	  END{printf "velg.elf: flash %d of %d B (%.1f %%, %d B free), RAM %d of %d B (%.1f %%, %d B free for the stack)\n", \
	  f, flash, 100*f/flash, flash-f, r, ram, 100*r/ram, ram-r}'

flash: $(B)/velg.hex
	avrdude -p m328p -c arduino -P $(PORT) -b 115200 -U flash:w:$<:i

fuses:
	avrdude -p m328p -c usbasp -U lfuse:w:0xFF:m -U hfuse:w:0xDE:m -U efuse:w:0xFD:m

clean:
	rm -rf $(B)
