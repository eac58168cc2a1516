#!/bin/sh
# Cortex-M4 instruction count of the firmware app's ISR under QEMU (benchmark, not a test).
# Usage: tests/isr_icount/run.sh <cm4 build dir> [--profile]
#   the build dir must have built hinf_fw_app (e.g. cmake --preset cm4 && cmake --build build/cm4)
# Reuses tests/target's startup, semihosting and linker script (read only).
set -eu
B=$(cd "$1" && pwd); shift
HERE=$(cd "$(dirname "$0")" && pwd); SRC=$(cd "$HERE/../.." && pwd); T=$SRC/tests/target
W=$B/isr_icount; mkdir -p "$W"
FL="-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -O3 -std=c++17 -fno-exceptions -fno-rtti -fno-threadsafe-statics -ffunction-sections -fdata-sections"
for f in "$HERE/image_main.cpp" "$T/startup.cpp" "$T/semihosting.cpp" "$T/golden_check.cpp"; do
  arm-none-eabi-g++ $FL -I"$SRC/firmware" -I"$SRC/hal/include" -I"$B/generated" -I"$T" -c "$f" -o "$W/$(basename "$f" .cpp).o"
done
arm-none-eabi-g++ $FL -T"$T/mps2_an386.ld" -nostartfiles --specs=nano.specs -Wl,--gc-sections "$W"/*.o \
  "$B/firmware/libhinf_fw_app.a" "$B/firmware/libhinf_fw_tables.a" "$B/firmware/libhinf_fw_control.a" "$B/firmware/libhinf_fw.a" -o "$W/isr_icount.elf"
rm -f "$W/trace.fifo"; mkfifo "$W/trace.fifo"
/usr/bin/python3 "$HERE/count.py" "$W/isr_icount.elf" "$W/trace.fifo" "$@" > "$W/count.txt" &
P=$!
qemu-system-arm -M mps2-an386 -nographic -monitor none -semihosting-config enable=on,target=native \
  -singlestep -d exec,nochain -D "$W/trace.fifo" -kernel "$W/isr_icount.elf" > /dev/null 2>&1
wait $P
cat "$W/count.txt"
