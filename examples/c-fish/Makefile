# The fish controller from C, with nothing but make, cargo and a C compiler.
#
#   make              the static library (cargo) and its headers, then build/fish and build/errors
#   make run          flies the paper's 8 targets: the transcript goes to build/fish.txt
#   make test         the error-code test (exits non-zero on a failure)
#   make TARGET=thumbv7em-none-eabihf lib   the library for a Cortex-M4F (no C programs)
#
# Dropping tsov into another Makefile project takes the three variables below and one rule:
# TSOV_LIB (the archive cargo builds), TSOV_INCLUDE (the generated headers) and TSOV_LDLIBS
# (what the Rust standard library needs on a hosted target; nothing on bare metal).
CARGO ?= cargo
CC ?= cc
CFLAGS ?= -std=c11 -O2 -Wall -Wextra -Wpedantic -Werror
# The transcript equals the Rust host's only without fused multiply-adds (the Rust side never
# fuses; GCC would on targets with an FMA instruction).
CFLAGS += -ffp-contract=off
TARGET ?=
CARGO_TARGET_DIR ?= target
BUILD ?= build

ifeq ($(TARGET),)
TSOV_LIB := $(CARGO_TARGET_DIR)/release/libtsov_fish.a
CARGO_FLAGS :=
else
TSOV_LIB := $(CARGO_TARGET_DIR)/$(TARGET)/release/libtsov_fish.a
CARGO_FLAGS := --target $(TARGET)
endif
TSOV_INCLUDE := include
# `cargo rustc --release -- --print native-static-libs` lists them for a hosted target.
TSOV_LDLIBS := -lm -lpthread -ldl

.PHONY: all lib run test clean
all: $(BUILD)/fish $(BUILD)/errors

# Always ask cargo: it rebuilds only when the spec or the sources changed, and (re)writes the
# headers in include/ from its build script.
lib:
	CARGO_TARGET_DIR=$(CARGO_TARGET_DIR) $(CARGO) build --locked --release $(CARGO_FLAGS)

# The empty recipe makes make look at the archive's time again after cargo ran, so that the
# programs are relinked against a rebuilt library.
$(TSOV_LIB): lib ;

$(BUILD)/fish: main.c $(TSOV_LIB) | $(BUILD)
	$(CC) $(CFLAGS) -I$(TSOV_INCLUDE) $< $(TSOV_LIB) $(TSOV_LDLIBS) -o $@

$(BUILD)/errors: errors.c $(TSOV_LIB) | $(BUILD)
	$(CC) $(CFLAGS) -I$(TSOV_INCLUDE) $< $(TSOV_LIB) $(TSOV_LDLIBS) -o $@

$(BUILD):
	mkdir -p $@

run: $(BUILD)/fish
	$(BUILD)/fish > $(BUILD)/fish.txt

test: $(BUILD)/errors
	$(BUILD)/errors

clean:
	rm -rf $(BUILD)
