// One console reply line, built without stdio or heap and written to the HAL byte stream:
//   TextLine().s("ok speed ").i(value).send();
// Up to 223 characters (silently cut there) plus the newline. MAIN LOOP ONLY: kept out of line
// and compiled for size ([[gnu::cold]]: it is on no time path).
#pragma once

#include <cstddef>
#include <cstdint>

#include "hal/hal.h"

namespace hinf::app {

struct TextLine {
  // User-provided: `TextLine()` then does not zero the 224-byte buffer first (value
  // initialisation would, at every reply); only buf[0, n) is ever read.
  TextLine() {}
  char buf[224];
  std::size_t n = 0;
  [[gnu::noinline, gnu::cold]] TextLine& s(const char* t) {
    while (*t && n + 1 < sizeof buf) buf[n++] = *t++;
    return *this;
  }
  // Decimal, exact for every int64 (the magnitude of INT64_MIN taken without overflow).
  [[gnu::noinline, gnu::cold]] TextLine& i(std::int64_t v) {
    char tmp[24];
    int k = 0;
    const bool neg = v < 0;
    std::uint64_t u = neg ? static_cast<std::uint64_t>(-(v + 1)) + 1U : static_cast<std::uint64_t>(v);
    do {
      tmp[k++] = static_cast<char>('0' + u % 10U);
      u /= 10U;
    } while (u && k < 23);
    if (neg && n + 1 < sizeof buf) buf[n++] = '-';
    while (k > 0 && n + 1 < sizeof buf) buf[n++] = tmp[--k];
    return *this;
  }
  [[gnu::noinline, gnu::cold]] void send() {
    buf[n++] = '\n';  // n + 1 < sizeof buf always holds after s()/i()
    hinf::hal::stream_write(reinterpret_cast<const std::uint8_t*>(buf), n);
  }
  // TextLine().s(t).send() in one call (the reply lines that are one constant text; a call site
  // costs one call instead of three plus the buffer set-up).
  [[gnu::noinline, gnu::cold]] static void say(const char* t) { TextLine().s(t).send(); }
};

}  // namespace hinf::app
