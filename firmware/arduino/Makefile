# Builds the Nano sketches with Debian's AVR toolchain (gcc-avr, avr-libc, arduino-core-avr) and the
# simavr harness (libsimavr-dev). `make BUILD=/tmp/x` puts everything outside the source tree.
# Each ELF gets a size report; the build fails over 30720 B flash or 1536 B static RAM.
# `make DEFINES=-DNAME=VALUE` compiles a variant (into its own BUILD directory).
BUILD ?= build
ARDUINO ?= /usr/share/arduino/hardware/arduino/avr
FLASH_LIMIT ?= 30720
RAM_LIMIT ?= 1536

CORE_DIR := $(ARDUINO)/cores/arduino
VARIANT_DIR := $(ARDUINO)/variants/eightanaloginputs
LIB_DIR := $(ARDUINO)/libraries
HERE := $(dir $(abspath $(lastword $(MAKEFILE_LIST))))

CC := avr-gcc
CXX := avr-g++
MCU_FLAGS := -mmcu=atmega328p -DF_CPU=16000000L -DARDUINO=10819 -DARDUINO_AVR_NANO -DARDUINO_ARCH_AVR
DEFINES ?=
COMMON := $(MCU_FLAGS) $(DEFINES) -Os -flto -ffunction-sections -fdata-sections -Wall \
	-DDECIMAL_DIG=__DECIMAL_DIG__ \
	-I$(CORE_DIR) -I$(VARIANT_DIR) -I$(LIB_DIR)/Wire/src -I$(LIB_DIR)/Wire/src/utility \
	-I$(LIB_DIR)/SoftwareSerial/src
CFLAGS := $(COMMON) -std=gnu11
CXXFLAGS := $(COMMON) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics
LDFLAGS := $(MCU_FLAGS) -Os -flto -Wl,--gc-sections

CORE_SRC := $(wildcard $(CORE_DIR)/*.c $(CORE_DIR)/*.cpp $(CORE_DIR)/*.S)
LIB_SRC := $(LIB_DIR)/Wire/src/Wire.cpp $(LIB_DIR)/Wire/src/utility/twi.c \
	$(LIB_DIR)/SoftwareSerial/src/SoftwareSerial.cpp
objs = $(patsubst /%,$(BUILD)/obj/%.o,$(abspath $(1)))

BRIDGE_SRC := $(HERE)sbmb_bridge/sbmb_bridge.ino \
	$(wildcard $(HERE)sbmb_bridge/*.c $(HERE)sbmb_bridge/*.cpp)
RC_SRC := $(HERE)rc_standalone/rc_standalone.ino \
	$(wildcard $(HERE)rc_standalone/*.c $(HERE)rc_standalone/*.cpp)

.PHONY: all firmware harness size clean
all: firmware harness
firmware: $(BUILD)/sbmb_bridge.elf $(BUILD)/rc_standalone.elf
harness: $(BUILD)/sbmb_simavr

$(BUILD)/obj/%.c.o: /%.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@
$(BUILD)/obj/%.cpp.o: /%.cpp
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS) -c $< -o $@
$(BUILD)/obj/%.ino.o: /%.ino
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS) -x c++ -include Arduino.h -c $< -o $@
$(BUILD)/obj/%.S.o: /%.S
	@mkdir -p $(dir $@)
	$(CC) $(MCU_FLAGS) -x assembler-with-cpp -I$(CORE_DIR) -I$(VARIANT_DIR) -c $< -o $@

# Size check: flash = .text + .data, static RAM = .data + .bss + .noinit.
SIZE_CHECK = avr-size -A $(1) | awk -v f=$(FLASH_LIMIT) -v r=$(RAM_LIMIT) -v n=$$(basename $(1)) ' \
		$$1==".text"{t=$$2} $$1==".data"{d=$$2} $$1==".bss"{b=$$2} $$1==".noinit"{z=$$2} \
		END{flash=t+d; ram=d+b+z; printf "%s: flash %d / %d B (%.1f%%), static RAM %d / %d B (%.1f%%)\n", \
		n, flash, f, 100*flash/f, ram, r, 100*ram/r; \
		if (flash>f || ram>r) {print n ": over the limit" > "/dev/stderr"; exit 1}}' \

define link_and_check
	$(CC) $(LDFLAGS) $^ -o $@ -lm
	@$(call SIZE_CHECK,$@) || { rm -f $@; exit 1; }
endef

$(BUILD)/sbmb_bridge.elf: $(call objs,$(BRIDGE_SRC) $(CORE_SRC) $(LIB_SRC))
	$(link_and_check)
$(BUILD)/rc_standalone.elf: $(call objs,$(RC_SRC) $(CORE_SRC))
	$(link_and_check)

$(BUILD)/sbmb_simavr: $(HERE)simavr_harness/sbmb_simavr.c
	@mkdir -p $(dir $@)
	gcc -O2 -Wall -I/usr/include/simavr $< -o $@ -lsimavr -lutil

size: firmware
	@for elf in $(BUILD)/sbmb_bridge.elf $(BUILD)/rc_standalone.elf; do $(call SIZE_CHECK,$$elf) || exit 1; done

clean:
	rm -rf $(BUILD)
