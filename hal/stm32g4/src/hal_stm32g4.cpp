// STM32G431 back end of the HAL contract (hal/hal.h), register level (registers.h).
//
// Peripherals and what they do for the drive:
//   clock   HSI16 -> PLL (M = 4, N = 85, R = 2) = 170 MHz SYSCLK = HCLK = PCLK1 = PCLK2, range 1
//           boost mode, 4 flash wait states (RM0440 6.1.5, 7.2.3, Table 29)
//   TIM1    centre-aligned mode 1, ARR = board::pwm_arr_ticks, PWM mode 1 on CH1..3 with preload
//           (compare values apply at the next update event), dead time = board::dead_time_ticks,
//           CH4 in PWM mode 2 at ARR - 1 -> OC4REF rises one tick before the counter peak ->
//           TRGO2 (MMS2 = OC4REF) triggers the injected conversions at the peak; break input ->
//           MOE cleared by hardware, outputs at their idle (low) level
//   ADC1/2  injected sequences of two conversions each (ADC1: i_a, v_bus; ADC2: i_b, i_c), same
//           sample times, both on TIM1_TRGO2; self-calibration at start; the ADC1 end-of-
//           injected-sequence interrupt runs hinf::app::isr_adc_eoc() (the firmware's ISR);
//           the current-offset measurement is the firmware's (offset_cal state, gates off)
//   TIM2    32-bit free-running 1 MHz counter: time_us()
//   UART    LPUART1 or USART2 (the ST-LINK virtual COM port), 115200 8N1, RX by circular DMA into
//           a ring, TX by DMA from a double buffer (no interrupt: the main loop services it)
//   IWDG    ~50 ms, refreshed by the main loop only while the PWM ISR keeps running
//   NVIC    ADC1_2 priority 1, TIM1 break priority 0 (pre-empts the ISR), nothing else enabled
#include "hal_stm32g4/backend.h"

#include <cstddef>
#include <cstdint>
#include <initializer_list>

#include "board/board_config.h"
#include "hal/hal.h"
#include "hal_board/pins.h"
#include "hal_stm32g4/registers.h"

namespace hinf::hal {
namespace stm32 {
namespace {

namespace bp = board_pins;

// ---- compile-time checks of the board constants against the timer and the ADC ----
constexpr std::uint32_t kDtg = tim1::dtg_code(board::dead_time_ticks);
static_assert(kDtg <= 0xFFU, "dead time too long for TIM1 DTG (RM0440 28.6.20)");
static_assert(tim1::dtg_ticks(kDtg) >= board::dead_time_ticks, "DTG rounds the dead time up");
static_assert(board::f_timer_Hz == 170e6, "TIM1 kernel clock = 170 MHz (this back end's clock tree)");
static_assert(board::pwm_arr_ticks >= 2U, "ARR - 1 must be a valid trigger point");
static_assert(board::adc_bits == 12U, "the ADCs run at 12-bit resolution (CFGR.RES = 00)");
// two conversions of 25 ADC cycles at 42.5 MHz = 1.18 us: within the board file's conversion delay
static_assert(2.0 * 25.0 / 42.5e6 * 1e9 <= board::adc_conversion_delay_ns, "injected sequence fits the board's conversion delay");
static_assert(bp::kIa.adc == 1U && bp::kVbus.adc == 1U && bp::kIb.adc == 2U && bp::kIc.adc == 2U,
              "injected sequences: ADC1 = (i_a, v_bus), ADC2 = (i_b, i_c)");

constexpr std::uint32_t kSysclk_Hz = 170000000U;
constexpr std::uint32_t kBaud = 115200U;

void delay_cycles(std::uint32_t n) {
  for (std::uint32_t k = 0; k < n; ++k) __asm__ volatile("nop");
}

void gpio_mode(const Pin& p, std::uint32_t mode) {
  Gpio& g = GPIO(p.port);
  const unsigned s = 2U * p.pin;
  g.MODER = (g.MODER & ~(3U << s)) | (mode << s);
}
void gpio_af(const Pin& p, bool very_high_speed) {
  if (p.port == kNoPort) return;
  Gpio& g = GPIO(p.port);
  const unsigned r = p.pin >> 3U, s = 4U * (p.pin & 7U);
  g.AFR[r] = (g.AFR[r] & ~(0xFU << s)) | (std::uint32_t{p.af} << s);
  if (very_high_speed) g.OSPEEDR = g.OSPEEDR | (3U << (2U * p.pin));
  gpio_mode(p, 2U);
}
void gpio_pull(const Pin& p, std::uint32_t pupd) {
  Gpio& g = GPIO(p.port);
  const unsigned s = 2U * p.pin;
  g.PUPDR = (g.PUPDR & ~(3U << s)) | (pupd << s);
}
void gpio_write(const Pin& p, bool high) {
  if (p.port == kNoPort) return;
  GPIO(p.port).BSRR = high ? (1U << p.pin) : (1U << (p.pin + 16U));
}

void nvic_enable(unsigned irq, unsigned prio) {
  auto* ipr = reinterpret_cast<volatile std::uint8_t*>(kNvicIpr);
  ipr[irq] = static_cast<std::uint8_t>(prio << (8U - kNvicPrioBits));
  core_reg(kNvicIser + 4U * (irq / 32U)) = 1U << (irq % 32U);
}

// ---- clock tree (RM0440 6.1.5 "dynamic voltage scaling", 7.2 "clocks") ----
void clock_init() {
  Rcc& rcc = RCC();
  rcc.APB1ENR1 = rcc.APB1ENR1 | rcc::APB1ENR1_PWREN;
  (void)rcc.APB1ENR1;
  // Range 1 boost, in the order of RM0440 6.1.5: AHB prescaler /2 first, then R1MODE = 0, then
  // the wait states, then the new clock, then (after >= 1 us) AHB /1.
  rcc.CFGR = (rcc.CFGR & ~rcc::CFGR_HPRE_Msk) | rcc::CFGR_HPRE_DIV2;
  PWR().CR5 = PWR().CR5 & ~pwr::CR5_R1MODE;
  while ((PWR().SR2 & pwr::SR2_VOSF) != 0U) {
  }
  FLASH().ACR = (FLASH().ACR & ~flash::ACR_LATENCY_Msk) | flash::ACR_LATENCY_4WS | flash::ACR_PRFTEN |
                flash::ACR_ICEN | flash::ACR_DCEN;
  while ((FLASH().ACR & flash::ACR_LATENCY_Msk) != flash::ACR_LATENCY_4WS) {
  }
  rcc.CR = rcc.CR | rcc::CR_HSION;
  while ((rcc.CR & rcc::CR_HSIRDY) == 0U) {
  }
  // VCO in = 16 / 4 = 4 MHz (2.66..16), VCO = 4 * 85 = 340 MHz (96..344), R = /2 -> 170 MHz
  rcc.PLLCFGR = rcc::PLLCFGR_PLLSRC_HSI16 | ((4U - 1U) << rcc::PLLCFGR_PLLM_Pos) | (85U << rcc::PLLCFGR_PLLN_Pos) |
                (0U << rcc::PLLCFGR_PLLR_Pos) | rcc::PLLCFGR_PLLREN;
  rcc.CR = rcc.CR | rcc::CR_PLLON;
  while ((rcc.CR & rcc::CR_PLLRDY) == 0U) {
  }
  // the switch above 80 MHz goes through AHB / 2 for at least 1 us (RM0440 7.2.7); HPRE is /2 already
  rcc.CFGR = (rcc.CFGR & ~3U) | rcc::CFGR_SW_PLL;
  while ((rcc.CFGR & rcc::CFGR_SWS_Msk) != rcc::CFGR_SWS_PLL) {
  }
  delay_cycles(200U);  // >= 1 us at 85 MHz
  rcc.CFGR = rcc.CFGR & ~rcc::CFGR_HPRE_Msk;
}

// ---- TIM1: PWM, dead time, TRGO2, break (RM0440 28.3) ----
// The update event must come at the extremum the board file names (the control laws' delay model
// depends on it). RM0440 (repetition counter, centre-aligned mode, odd RCR): the update comes at the
// overflow when RCR was written before the counter was enabled, which tim1_init does. UNCONFIRMED on
// hardware, so it is checked: wait for the first update flag and read the direction (DIR = 1:
// counting down, the update was at the peak). A wrong phase keeps the gates disabled for good
// (gates_enable refuses: the drive reports `gates refused`), never a silently wrong delay.
bool g_update_phase_ok = false;
bool tim1_update_phase_ok() {
  Tim1& t = TIM1();
  t.SR = ~tim1::SR_UIF;  // rc_w0
  for (std::uint32_t n = 0; n < 4U * board::pwm_arr_ticks; ++n) {  // > one PWM period of polling
    if ((t.SR & tim1::SR_UIF) != 0U) {
      const bool down = (t.CR1 & tim1::CR1_DIR) != 0U;
      return board::pwm_update_at_peak ? down : true;  // RCR = 0: both extrema update, either is right
    }
  }
  return false;  // no update event at all
}

void tim1_init() {
  Tim1& t = TIM1();
  RCC().APB2ENR = RCC().APB2ENR | rcc::APB2ENR_TIM1EN;
  (void)RCC().APB2ENR;
  t.CR1 = 0U;
  t.PSC = 0U;
  t.ARR = board::pwm_arr_ticks;
  // board timer.update_event: "peak" -> RCR = 1 (update every second extremum, phased to the
  // overflow: see the timing note in backend.h and tim1_update_phase_ok); "valley" -> RCR = 0.
  t.RCR = board::pwm_update_at_peak ? 1U : 0U;
  t.CCMR1 = tim1::CCMR_OC_A_PWM1 | tim1::CCMR_OC_A_PE | tim1::CCMR_OC_B_PWM1 | tim1::CCMR_OC_B_PE;
  t.CCMR2 = tim1::CCMR_OC_A_PWM1 | tim1::CCMR_OC_A_PE | tim1::CCMR_OC_B_PWM2 | tim1::CCMR_OC_B_PE;
  const std::uint32_t mid = (board::pwm_arr_ticks + 1U) / 2U;
  t.CCR1 = mid;
  t.CCR2 = mid;
  t.CCR3 = mid;
  t.CCR4 = board::pwm_arr_ticks - 1U;  // OC4REF rises at CNT = ARR - 1 (counting up): the peak
  std::uint32_t ccer = tim1::ccer_e(1) | tim1::ccer_e(2) | tim1::ccer_e(3);
  if (bp::kHasComplementary) ccer |= tim1::ccer_ne(1) | tim1::ccer_ne(2) | tim1::ccer_ne(3);
  t.CCER = ccer;  // CC4 output not enabled: OC4REF is internal only
  t.CR2 = tim1::MMS2_OC4REF << tim1::CR2_MMS2_Pos;  // OISx = OISxN = 0: idle low (all off)
  // OSSI = OSSR = 1: with MOE = 0 the outputs are driven to their idle level (low), not floating.
  // Break: enabled, polarity from the pin map, digital filter 4 (f_DTS/2, N = 6: 70 ns).
  t.AF1 = tim1::AF1_BKINE;
  t.BDTR = kDtg | tim1::BDTR_OSSI | tim1::BDTR_OSSR | tim1::BDTR_BKE | (bp::kBreakActiveHigh ? tim1::BDTR_BKP : 0U) |
           (4U << tim1::BDTR_BKF_Pos);
  t.EGR = tim1::EGR_UG;  // load PSC/ARR/CCR preloads
  t.SR = 0U;
  t.DIER = tim1::DIER_BIE;
  t.CR1 = tim1::CR1_CMS_CENTER1 | tim1::CR1_ARPE | tim1::CR1_CEN;
  g_update_phase_ok = tim1_update_phase_ok();
}

// ---- ADC1/ADC2 injected conversions (RM0440 21.4) ----
void adc_enable(Adc& a) {
  a.CR = 0U;  // DEEPPWD = 0
  a.CR = adc::CR_ADVREGEN;
  delay_cycles(20U * 170U);  // tADCVREG_STUP = 20 us (datasheet)
  a.CR = adc::CR_ADVREGEN | adc::CR_ADCAL;  // single-ended calibration (ADCALDIF = 0)
  while ((a.CR & adc::CR_ADCAL) != 0U) {
  }
  delay_cycles(16U);  // >= 4 ADC clock cycles between ADCAL = 0 and ADEN = 1
  a.ISR = adc::ISR_ADRDY;
  a.CR = adc::CR_ADVREGEN | adc::CR_ADEN;
  while ((a.ISR & adc::ISR_ADRDY) == 0U) {
  }
}
void adc_sample_time(Adc& a, std::uint8_t ch) {
  if (ch < 10U) {
    a.SMPR1 = (a.SMPR1 & ~(7U << (3U * ch))) | (adc::kSmp12c5 << (3U * ch));
  } else {
    a.SMPR2 = (a.SMPR2 & ~(7U << (3U * (ch - 10U)))) | (adc::kSmp12c5 << (3U * (ch - 10U)));
  }
}
std::uint32_t jsqr2(std::uint8_t ch1, std::uint8_t ch2) {
  return (2U - 1U) | (adc::JEXTSEL_TIM1_TRGO2 << adc::JSQR_JEXTSEL_Pos) | (1U << adc::JSQR_JEXTEN_Pos) |
         (std::uint32_t{ch1} << adc::jsq_pos(1)) | (std::uint32_t{ch2} << adc::jsq_pos(2));
}
void adc_init() {
  Rcc& rcc = RCC();
  rcc.CCIPR = (rcc.CCIPR & ~(3U << rcc::CCIPR_ADC12SEL_Pos)) | (2U << rcc::CCIPR_ADC12SEL_Pos);
  rcc.AHB2ENR = rcc.AHB2ENR | rcc::AHB2ENR_ADC12EN;
  (void)rcc.AHB2ENR;
  ADC12().CCR = adc::CCR_CKMODE_HCLK_DIV4;  // independent mode, synchronous clock
  for (const AdcInput* in : {&bp::kIa, &bp::kIb, &bp::kIc, &bp::kVbus}) {
    if (in->pin.port != kNoPort) gpio_mode(in->pin, 3U);  // analog
  }
  adc_enable(ADC1());
  adc_enable(ADC2());
  for (Adc* a : {&ADC1(), &ADC2()}) a->CFGR = adc::CFGR_JQDIS;  // 12-bit, right aligned, no queue
  adc_sample_time(ADC1(), bp::kIa.channel);
  adc_sample_time(ADC1(), bp::kVbus.channel);
  adc_sample_time(ADC2(), bp::kIb.channel);
  adc_sample_time(ADC2(), bp::kIc.channel);
  ADC1().JSQR = jsqr2(bp::kIa.channel, bp::kVbus.channel);
  ADC2().JSQR = jsqr2(bp::kIb.channel, bp::kIc.channel);
  ADC1().ISR = adc::ISR_JEOS | adc::ISR_JEOC;
  ADC2().ISR = adc::ISR_JEOS | adc::ISR_JEOC;
  ADC1().IER = adc::IER_JEOSIE;
  ADC2().CR = ADC2().CR | adc::CR_JADSTART;  // armed: wait for the trigger
  ADC1().CR = ADC1().CR | adc::CR_JADSTART;
}

// ---- on-chip op-amps (RM0440 25.5; only the boards whose pin map asks for them) ----
constexpr std::uintptr_t kOpampCsr = 0x40010300U;  // OPAMP1_CSR; OPAMPx at + 4 (x - 1)
void opamp_init() {
  if (!bp::kUseOpamps) return;
  RCC().APB2ENR = RCC().APB2ENR | rcc::APB2ENR_SYSCFGEN;  // OPAMP/COMP share the SYSCFG clock
  for (unsigned k = 0; k < 3U; ++k) {
    gpio_mode(bp::kOpampIn[k], 3U);
    // OPAEN 0, VP_SEL[3:2] = 0 (VINP0), VM_SEL[6:5] = 3 (follower), OPAHSM 7 = 1, OPAINTOEN 8 = 1
    core_reg(kOpampCsr + 4U * k) = (1U << 0) | (3U << 5) | (1U << 7) | (1U << 8);
  }
}

// ---- TIM2: 1 MHz time base ----
void tim2_init() {
  RCC().APB1ENR1 = RCC().APB1ENR1 | rcc::APB1ENR1_TIM2EN;
  (void)RCC().APB1ENR1;
  Tim2& t = TIM2();
  t.PSC = kSysclk_Hz / 1000000U - 1U;
  t.ARR = 0xFFFFFFFFU;
  t.EGR = 1U;
  t.CR1 = 1U;
}

// ---- UART with DMA (RM0440 37.5.20 "continuous communication using DMA") ----
constexpr std::size_t kRxRing = 256U, kTxBuf = 256U;
std::uint8_t g_rx_ring[kRxRing];
std::size_t g_rx_tail = 0U;                  // next byte to read
std::uint8_t g_tx_buf[2][kTxBuf];
std::size_t g_tx_fill = 0U;                  // bytes queued in g_tx_buf[g_tx_side]
unsigned g_tx_side = 0U;                     // buffer being filled (the other one may be in flight)
constexpr unsigned kDmaRx = 1U, kDmaTx = 2U;  // DMA1 channels 1 and 2 (DMAMUX channels 0 and 1)

Usart& uart() { return periph<Usart>(bp::kUart == Uart::lpuart1 ? kLpuart1Base : kUsart2Base); }
DmaChannel& dma_ch(unsigned ch) { return DMA1().CH[ch - 1U]; }

void uart_init() {
  Rcc& rcc = RCC();
  rcc.AHB1ENR = rcc.AHB1ENR | rcc::AHB1ENR_DMA1EN | rcc::AHB1ENR_DMAMUX1EN;
  if (bp::kUart == Uart::lpuart1) {
    rcc.APB1ENR2 = rcc.APB1ENR2 | rcc::APB1ENR2_LPUART1EN;
  } else {
    rcc.APB1ENR1 = rcc.APB1ENR1 | rcc::APB1ENR1_USART2EN;
  }
  (void)rcc.APB1ENR1;
  gpio_af(bp::kUartTx, false);
  gpio_af(bp::kUartRx, false);
  gpio_pull(bp::kUartRx, 1U);
  Usart& u = uart();
  u.CR1 = 0U;
  // LPUART: BRR = 256 f_ck / baud (RM0440 38.4.7); USART, oversampling 16: BRR = f_ck / baud
  u.BRR = bp::kUart == Uart::lpuart1
              ? static_cast<std::uint32_t>((std::uint64_t{256U} * kSysclk_Hz + kBaud / 2U) / kBaud)
              : (kSysclk_Hz + kBaud / 2U) / kBaud;
  u.CR3 = usart::CR3_DMAR | usart::CR3_DMAT;
  const bool lp = bp::kUart == Uart::lpuart1;
  DMAMUX1().CCR[kDmaRx - 1U] = lp ? dma::kReqLpuart1Rx : dma::kReqUsart2Rx;
  DMAMUX1().CCR[kDmaTx - 1U] = lp ? dma::kReqLpuart1Tx : dma::kReqUsart2Tx;
  DmaChannel& rx = dma_ch(kDmaRx);
  rx.CPAR = static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(&u.RDR));
  rx.CMAR = static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(g_rx_ring));
  rx.CNDTR = kRxRing;
  rx.CCR = dma::CCR_MINC | dma::CCR_CIRC | dma::CCR_EN;  // 8-bit both sides, peripheral -> memory
  dma_ch(kDmaTx).CPAR = static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(&u.TDR));
  u.CR1 = usart::CR1_UE | usart::CR1_RE | usart::CR1_TE;
}

bool tx_dma_idle() {
  DmaChannel& tx = dma_ch(kDmaTx);
  return (tx.CCR & dma::CCR_EN) == 0U || tx.CNDTR == 0U;
}

// ---- IWDG: LSI 32 kHz / 8 = 4 kHz, reload 200 -> 50 ms (RM0440 41.3) ----
void iwdg_init() {
  Iwdg& w = IWDG();
  w.KR = 0xCCCCU;
  w.KR = 0x5555U;
  w.PR = 1U;  // /8
  w.RLR = 200U;
  while (w.SR != 0U) {
  }
  w.KR = 0xAAAAU;
}

volatile std::uint32_t g_isr_count = 0U;  // incremented by the ADC ISR (watchdog liveness)
std::uint32_t g_isr_count_seen = 0U;

}  // namespace

void board_init() {
  core_reg(kScbVtor) = kFlashBase;
  clock_init();
  Rcc& rcc = RCC();
  rcc.AHB2ENR = rcc.AHB2ENR | 0x7FU;  // GPIOA..GPIOG
  (void)rcc.AHB2ENR;
  // gates off before the timer drives anything: enable pins low, outputs low
  for (const Pin& p : bp::kEnable) {
    if (p.port == kNoPort) continue;
    gpio_write(p, false);
    gpio_mode(p, 1U);
  }
  tim1_init();
  for (const Pin& p : bp::kPwmHigh) gpio_af(p, true);
  if (bp::kHasComplementary) {
    for (const Pin& p : bp::kPwmLow) gpio_af(p, true);
  }
  gpio_pull(bp::kBreakIn, bp::kBreakActiveHigh ? 2U : 1U);
  gpio_af(bp::kBreakIn, false);
  opamp_init();
  tim2_init();
  uart_init();
}

void start_interrupts() {
  adc_init();
  nvic_enable(kIrqTim1Brk, 0U);
  nvic_enable(kIrqAdc12, 1U);
  __asm__ volatile("cpsie i" ::: "memory");
  iwdg_init();
}

void main_loop_service() {
  // TX: when the DMA is done with the other buffer, send what was queued.
  if (g_tx_fill != 0U && tx_dma_idle()) {
    DmaChannel& tx = dma_ch(kDmaTx);
    tx.CCR = 0U;
    tx.CMAR = static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(g_tx_buf[g_tx_side]));
    tx.CNDTR = static_cast<std::uint32_t>(g_tx_fill);
    tx.CCR = dma::CCR_MINC | dma::CCR_DIR_M2P | dma::CCR_EN;
    g_tx_side ^= 1U;
    g_tx_fill = 0U;
  }
  uart().ICR = usart::ICR_ERRORS;  // an overrun must not stop the receiver
  // The watchdog is refreshed by the firmware's main loop (hal::watchdog_kick), not here.
}


// ---- interrupt handlers (vector table: startup.cpp) ----
// CALLED IN INTERRUPT CONTEXT: ADC1/ADC2 end of the injected sequence (ADC1 JEOS).
extern "C" __attribute__((section(".ccmram_text"))) void ADC1_2_IRQHandler() {
  ADC1().ISR = adc::ISR_JEOS | adc::ISR_JEOC;
  hinf::app::isr_adc_eoc();
  g_isr_count = g_isr_count + 1U;
}

// CALLED IN INTERRUPT CONTEXT: TIM1 break. The hardware has already cleared MOE (outputs idle);
// on boards with per-leg enable pins (L6230), pull those low as well.
extern "C" void TIM1_BRK_TIM15_IRQHandler() {
  for (const Pin& p : bp::kEnable) gpio_write(p, false);
  TIM1().DIER = TIM1().DIER & ~tim1::DIER_BIE;  // the latch (SR.BIF) stays for break_latched()
}

}  // namespace stm32

// ======================= the HAL contract =======================
using namespace stm32;

// Main loop (the firmware's protect_background): refresh the IWDG (KR = 0xAAAA reloads the
// counter from RLR, RM0440 41.3.2) only while the PWM ISR runs, so a stuck ISR or a stuck main
// loop both let it expire (~50 ms) and reset the MCU with the outputs off.
void watchdog_kick() {
  const std::uint32_t n = g_isr_count;
  if (n != g_isr_count_seen) {
    g_isr_count_seen = n;
    IWDG().KR = 0xAAAAU;
  }
}

std::uint16_t pwm_arr_ticks() { return board::pwm_arr_ticks; }

// CALLED IN INTERRUPT CONTEXT. Writes the preload registers (OCxPE = 1): applied at the next
// update event.
__attribute__((section(".ccmram_text"))) void pwm_write_compare(PwmCompare cmp) {
  Tim1& t = TIM1();
  t.CCR1 = cmp.a;
  t.CCR2 = cmp.b;
  t.CCR3 = cmp.c;
}

// CALLED IN INTERRUPT CONTEXT. ADC2's sequence has the same length, sample times and trigger as
// ADC1's, so it ends in the same ADC clock cycle; the wait is a bounded guard, not a delay.
__attribute__((section(".ccmram_text"))) AdcInjected adc_read_injected() {
  for (unsigned k = 0; k < 64U && (ADC2().ISR & adc::ISR_JEOS) == 0U; ++k) {
  }
  ADC2().ISR = adc::ISR_JEOS | adc::ISR_JEOC;
  return AdcInjected{static_cast<std::uint16_t>(ADC1().JDR[0]), static_cast<std::uint16_t>(ADC2().JDR[0]),
                     static_cast<std::uint16_t>(ADC2().JDR[1]), static_cast<std::uint16_t>(ADC1().JDR[1])};
}

bool gates_enable() {
  Tim1& t = TIM1();
  if (!g_update_phase_ok) return false;  // update event not at the board's extremum (tim1_init)
  if ((t.SR & tim1::SR_BIF) != 0U) return false;
  t.BDTR = t.BDTR | tim1::BDTR_MOE;
  if ((t.BDTR & tim1::BDTR_MOE) == 0U) return false;  // break input still active
  for (const Pin& p : board_pins::kEnable) gpio_write(p, true);
  return true;
}

void gates_disable() {
  TIM1().BDTR = TIM1().BDTR & ~tim1::BDTR_MOE;
  for (const Pin& p : board_pins::kEnable) gpio_write(p, false);
}

bool gates_enabled() { return (TIM1().BDTR & tim1::BDTR_MOE) != 0U; }

bool break_latched() { return (TIM1().SR & (tim1::SR_BIF | tim1::SR_B2IF | tim1::SR_SBIF)) != 0U; }

void break_clear() {
  Tim1& t = TIM1();
  t.SR = ~(tim1::SR_BIF | tim1::SR_B2IF | tim1::SR_SBIF);  // rc_w0: write 0 to clear
  t.DIER = t.DIER | tim1::DIER_BIE;
}

std::uint32_t time_us() { return TIM2().CNT; }

// No encoder on either board: the firmware is sensorless; the `true` angle source is for the
// emulator only. Returns 0.
std::uint32_t position_sensor_q32() { return 0U; }
bool position_sensor_present() { return false; }

std::size_t stream_read(std::uint8_t* dst, std::size_t max) {
  const std::size_t head = kRxRing - dma_ch(kDmaRx).CNDTR;  // next byte the DMA will write
  std::size_t n = 0U;
  while (n < max && g_rx_tail != head) {
    dst[n++] = g_rx_ring[g_rx_tail];
    g_rx_tail = (g_rx_tail + 1U) % kRxRing;
  }
  return n;
}

std::size_t stream_write(const std::uint8_t* src, std::size_t len) {
  std::size_t n = 0U;
  while (n < len && g_tx_fill < kTxBuf) g_tx_buf[g_tx_side][g_tx_fill++] = src[n++];
  main_loop_service();
  return n;
}

// Debug probes: the latest value of each channel in RAM, for a debugger (hal.h).
ProbeBlock g_probes{};

}  // namespace hinf::hal
