# firmware_gcc.mk: build generated C for a Cortex-M4F with arm-none-eabi-gcc, the way a
# firmware Makefile uses impgen's make fragment. Run by `make firmware-gcc`; by hand:
#   make -f examples/firmware_gcc.mk SPEC=planar2
#   make -f examples/firmware_gcc.mk SPEC=ur5 GEN=build/ur5-single   (a float build)
# A float build must need no math library and no software floating point: the object's
# undefined symbols are listed and any but memset and memcpy (which gcc may emit for a
# loop that zeroes or copies an array; every C runtime has them) is an error.
SPEC ?= planar2
GEN ?= generated/$(SPEC)
ARM_CC ?= arm-none-eabi-gcc
ARM_SIZE ?= arm-none-eabi-size
ARM_CFLAGS ?= -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb -O2 \
    -fno-math-errno -ffunction-sections -Wall -Wextra -pedantic -Werror
OUT ?= build/firmware-gcc

include $(GEN)/$(SPEC).mk

SPEC_VAR := $(shell echo $(SPEC) | tr a-z A-Z)
SRCS := $($(SPEC_VAR)_SRCS)
HDRS := $($(SPEC_VAR)_HDRS)
CFLAGS_SPEC := $($(SPEC_VAR)_CFLAGS)

LDLIBS_SPEC := $($(SPEC_VAR)_LDLIBS)
OBJ := $(OUT)/$(notdir $(GEN))/$(SPEC).o

$(OBJ): $(SRCS) $(HDRS)
	mkdir -p $(@D)
	$(ARM_CC) $(ARM_CFLAGS) $(ARM_EXTRA) $(CFLAGS_SPEC) -c $(SRCS) -o $@
	$(ARM_SIZE) $@
	@if [ -z "$(strip $(LDLIBS_SPEC))" ]; then \
	    undefined=$$(arm-none-eabi-nm -u $@ | awk '{print $$2}' | grep -vx 'memset\|memcpy'); \
	    if [ -n "$$undefined" ]; then echo "$@ needs: $$undefined"; exit 1; fi; \
	    echo "$@: needs no libm and no soft-float helper (undefined: $$(arm-none-eabi-nm -u $@ | awk '{print $$2}' | tr '\n' ' '))"; \
	fi
