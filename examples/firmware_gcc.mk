# firmware_gcc.mk: build generated C for a Cortex-M4F with arm-none-eabi-gcc, the way a
# firmware Makefile uses impgen's make fragment. Run by `make firmware-gcc`; by hand:
#   make -f examples/firmware_gcc.mk SPEC=planar2
SPEC ?= planar2
ARM_CC ?= arm-none-eabi-gcc
ARM_SIZE ?= arm-none-eabi-size
ARM_CFLAGS ?= -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb -O2 \
    -fno-math-errno -ffunction-sections -Wall -Wextra -pedantic -Werror
OUT ?= build/firmware-gcc

include generated/$(SPEC)/$(SPEC).mk

SPEC_VAR := $(shell echo $(SPEC) | tr a-z A-Z)
SRCS := $($(SPEC_VAR)_SRCS)
HDRS := $($(SPEC_VAR)_HDRS)
CFLAGS_SPEC := $($(SPEC_VAR)_CFLAGS)

$(OUT)/$(SPEC).o: $(SRCS) $(HDRS)
	mkdir -p $(@D)
	$(ARM_CC) $(ARM_CFLAGS) $(CFLAGS_SPEC) -c $(SRCS) -o $@
	$(ARM_SIZE) $@
