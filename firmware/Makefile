# The firmware core, C99, warnings as errors, for the three places it runs:
#   make -C firmware            the host (what the Python binding links) and both boards' cores
#   make -C firmware host|stm32f407|due
# The boards' cores need Debian's gcc-arm-none-eabi and libnewlib-arm-none-eabi; each
# build prints the size of its objects (text = flash, data + bss = RAM).
CORE := core/twr_laws.c core/twr_mahony.c core/twr_imu.c core/twr_estimators.c core/twr_runtime.c core/twr_version.c
# hello's firmware field: twr- and the commit, + for a changed tree (firmware/build_core.py does the same)
VERSION ?= twr-$(shell git rev-parse --short=7 HEAD 2>/dev/null || echo dev)$(shell git diff --quiet HEAD 2>/dev/null || echo +)
WARN := -std=c99 -Wall -Wextra -Werror -Wdouble-promotion -Wshadow -Wconversion -Wno-sign-conversion
OPT := -O2 -ffunction-sections -fdata-sections -DTWR_FIRMWARE_VERSION='"$(VERSION)"'
BUILD := build
ARM := arm-none-eabi-

STM32_FLAGS := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
DUE_FLAGS := -mcpu=cortex-m3 -mthumb -mfloat-abi=soft

.PHONY: all host stm32f407 due clean
all: host stm32f407 due

host: $(BUILD)/host/libtwrcore.a
stm32f407: $(BUILD)/stm32f407/libtwrcore.a
	$(ARM)size -t $<
due: $(BUILD)/due/libtwrcore.a
	$(ARM)size -t $<

$(BUILD)/host/%.o: core/%.c core/*.h
	@mkdir -p $(@D)
	$(CC) $(WARN) $(OPT) -fPIC -c $< -o $@
$(BUILD)/stm32f407/%.o: core/%.c core/*.h
	@mkdir -p $(@D)
	$(ARM)gcc $(WARN) $(OPT) $(STM32_FLAGS) -c $< -o $@
$(BUILD)/due/%.o: core/%.c core/*.h
	@mkdir -p $(@D)
	$(ARM)gcc $(WARN) $(OPT) $(DUE_FLAGS) -c $< -o $@

$(BUILD)/host/libtwrcore.a: $(patsubst core/%.c,$(BUILD)/host/%.o,$(CORE))
	$(AR) rcs $@ $^
$(BUILD)/stm32f407/libtwrcore.a: $(patsubst core/%.c,$(BUILD)/stm32f407/%.o,$(CORE))
	$(ARM)ar rcs $@ $^
$(BUILD)/due/libtwrcore.a: $(patsubst core/%.c,$(BUILD)/due/%.o,$(CORE))
	$(ARM)ar rcs $@ $^

clean:
	rm -rf $(BUILD)
