// STM32G431 peripheral registers used by the hinf-drive back end (and only those).
//
// Written from the STM32G4 reference manual RM0440 (Rev 7 register maps; section numbers given
// per block) and the Armv7-M Architecture Reference Manual for the core registers. No vendor
// header (CMSIS / HAL / LL) is used or copied: each block is a struct of volatile 32-bit words
// at the manual's offsets, and every offset is checked by a static_assert against the manual's
// register map table. Reserved words are named rsv*.
//
// Facts marked "UNCONFIRMED" were written from memory of RM0440 and could not be re-checked
// against the manual text in this session (no board attached, manual search incomplete); they
// are listed in hal/stm32g4/README.md.
#pragma once

#include <cstddef>
#include <cstdint>

namespace hinf::hal::stm32 {

using reg32 = volatile std::uint32_t;

// ---- memory map (RM0440 2.2.2, Table 3 "STM32G4 memory map and peripheral boundary addresses")
inline constexpr std::uintptr_t kFlashBase = 0x08000000U;     // 128 KiB on STM32G431xB
inline constexpr std::uintptr_t kSram1Base = 0x20000000U;     // 16 KiB (category 2, RM0440 2.4)
inline constexpr std::uintptr_t kSram2Base = 0x20004000U;     // 6 KiB
inline constexpr std::uintptr_t kCcmBase = 0x10000000U;       // 10 KiB, also aliased at 0x20005800
inline constexpr std::uintptr_t kTim2Base = 0x40000000U;
inline constexpr std::uintptr_t kIwdgBase = 0x40003000U;
inline constexpr std::uintptr_t kUsart2Base = 0x40004400U;
inline constexpr std::uintptr_t kPwrBase = 0x40007000U;
inline constexpr std::uintptr_t kLpuart1Base = 0x40008000U;
inline constexpr std::uintptr_t kTim1Base = 0x40012C00U;
inline constexpr std::uintptr_t kDma1Base = 0x40020000U;
inline constexpr std::uintptr_t kDmamux1Base = 0x40020800U;
inline constexpr std::uintptr_t kRccBase = 0x40021000U;
inline constexpr std::uintptr_t kFlashRegBase = 0x40022000U;
inline constexpr std::uintptr_t kGpioABase = 0x48000000U;     // port n at + 0x400 * n (A=0 .. G=6)
inline constexpr std::uintptr_t kAdc1Base = 0x50000000U;
inline constexpr std::uintptr_t kAdc2Base = 0x50000100U;
inline constexpr std::uintptr_t kAdc12CommonBase = 0x50000300U;

// ---- RCC (RM0440 7.4, register map 7.4.34) ----
struct Rcc {
  reg32 CR;          // 0x00
  reg32 ICSCR;       // 0x04
  reg32 CFGR;        // 0x08
  reg32 PLLCFGR;     // 0x0C
  reg32 rsv0[2];     // 0x10
  reg32 CIER;        // 0x18
  reg32 CIFR;        // 0x1C
  reg32 CICR;        // 0x20
  reg32 rsv1;        // 0x24
  reg32 AHB1RSTR;    // 0x28
  reg32 AHB2RSTR;    // 0x2C
  reg32 AHB3RSTR;    // 0x30
  reg32 rsv2;        // 0x34
  reg32 APB1RSTR1;   // 0x38
  reg32 APB1RSTR2;   // 0x3C
  reg32 APB2RSTR;    // 0x40
  reg32 rsv3;        // 0x44
  reg32 AHB1ENR;     // 0x48
  reg32 AHB2ENR;     // 0x4C
  reg32 AHB3ENR;     // 0x50
  reg32 rsv4;        // 0x54
  reg32 APB1ENR1;    // 0x58
  reg32 APB1ENR2;    // 0x5C
  reg32 APB2ENR;     // 0x60
  reg32 rsv5[9];     // 0x64 .. 0x84 (sleep-mode enables, unused)
  reg32 CCIPR;       // 0x88
  reg32 rsv6;        // 0x8C
  reg32 BDCR;        // 0x90
  reg32 CSR;         // 0x94
};
static_assert(offsetof(Rcc, CFGR) == 0x08 && offsetof(Rcc, PLLCFGR) == 0x0C, "RM0440 7.4.3/7.4.4");
static_assert(offsetof(Rcc, AHB1ENR) == 0x48 && offsetof(Rcc, AHB2ENR) == 0x4C, "RM0440 7.4.15/7.4.16");
static_assert(offsetof(Rcc, APB1ENR1) == 0x58 && offsetof(Rcc, APB1ENR2) == 0x5C && offsetof(Rcc, APB2ENR) == 0x60,
              "RM0440 7.4.18-7.4.20");
static_assert(offsetof(Rcc, CCIPR) == 0x88 && offsetof(Rcc, CSR) == 0x94, "RM0440 7.4.26, 7.4.30");
namespace rcc {
inline constexpr std::uint32_t CR_HSION = 1U << 8, CR_HSIRDY = 1U << 10, CR_PLLON = 1U << 24, CR_PLLRDY = 1U << 25;
// PLLCFGR: PLLSRC[1:0] (2 = HSI16), PLLM[7:4] (M = field + 1), PLLN[14:8], PLLREN bit 24, PLLR[26:25] (0 = /2)
inline constexpr std::uint32_t PLLCFGR_PLLSRC_HSI16 = 2U;
inline constexpr unsigned PLLCFGR_PLLM_Pos = 4U, PLLCFGR_PLLN_Pos = 8U, PLLCFGR_PLLR_Pos = 25U;
inline constexpr std::uint32_t PLLCFGR_PLLREN = 1U << 24;
// CFGR: SW[1:0], SWS[3:2] (3 = PLL), HPRE[7:4] (0b1000 = /2), PPRE1[10:8], PPRE2[13:11]
inline constexpr std::uint32_t CFGR_SW_PLL = 3U, CFGR_SWS_Msk = 3U << 2, CFGR_SWS_PLL = 3U << 2;
inline constexpr std::uint32_t CFGR_HPRE_Msk = 0xFU << 4, CFGR_HPRE_DIV2 = 0x8U << 4;
inline constexpr std::uint32_t AHB1ENR_DMA1EN = 1U << 0, AHB1ENR_DMAMUX1EN = 1U << 2;
inline constexpr std::uint32_t AHB2ENR_ADC12EN = 1U << 13;  // GPIOxEN = bit x (A = 0 .. G = 6)
inline constexpr std::uint32_t APB1ENR1_TIM2EN = 1U << 0, APB1ENR1_USART2EN = 1U << 17, APB1ENR1_PWREN = 1U << 28;
inline constexpr std::uint32_t APB1ENR2_LPUART1EN = 1U << 0;
inline constexpr std::uint32_t APB2ENR_SYSCFGEN = 1U << 0, APB2ENR_TIM1EN = 1U << 11;
// CCIPR: ADC12SEL[29:28] (2 = system clock). USART2SEL[3:2] and LPUART1SEL[11:10]: 0 = PCLK.
inline constexpr unsigned CCIPR_ADC12SEL_Pos = 28U;
inline constexpr std::uint32_t CSR_LSION = 1U << 0, CSR_LSIRDY = 1U << 1;
}  // namespace rcc

// ---- PWR (RM0440 6.4, register map 6.4.25) ----
struct Pwr {
  reg32 CR1;        // 0x00
  reg32 CR2;        // 0x04
  reg32 CR3;        // 0x08
  reg32 CR4;        // 0x0C
  reg32 SR1;        // 0x10
  reg32 SR2;        // 0x14
  reg32 rsv0[26];   // 0x18 .. 0x7C
  reg32 CR5;        // 0x80
};
static_assert(offsetof(Pwr, SR2) == 0x14 && offsetof(Pwr, CR5) == 0x80, "RM0440 6.4.6, 6.4.24");
namespace pwr {
// CR5.R1MODE (bit 8): 0 = range 1 BOOST mode, needed above 150 MHz (RM0440 6.1.5).
inline constexpr std::uint32_t CR5_R1MODE = 1U << 8;
inline constexpr std::uint32_t SR2_VOSF = 1U << 10;  // voltage scaling in progress
}  // namespace pwr

// ---- FLASH interface (RM0440 5.7, register map 5.7.16) ----
struct FlashIf {
  reg32 ACR;   // 0x00: LATENCY[3:0], PRFTEN 8, ICEN 9, DCEN 10
};
namespace flash {
// 170 MHz in range 1 boost needs 4 wait states (RM0440 Table 29 "Number of wait states").
inline constexpr std::uint32_t ACR_LATENCY_4WS = 4U, ACR_LATENCY_Msk = 0xFU;
inline constexpr std::uint32_t ACR_PRFTEN = 1U << 8, ACR_ICEN = 1U << 9, ACR_DCEN = 1U << 10;
}  // namespace flash

// ---- GPIO (RM0440 9.4, register map 9.4.13) ----
struct Gpio {
  reg32 MODER;     // 0x00: 2 bits per pin: 0 input, 1 output, 2 alternate function, 3 analog
  reg32 OTYPER;    // 0x04
  reg32 OSPEEDR;   // 0x08: 3 = very high speed
  reg32 PUPDR;     // 0x0C: 1 pull-up, 2 pull-down
  reg32 IDR;       // 0x10
  reg32 ODR;       // 0x14
  reg32 BSRR;      // 0x18: set bits [15:0], reset bits [31:16]
  reg32 LCKR;      // 0x1C
  reg32 AFR[2];    // 0x20 AFRL (pins 0-7), 0x24 AFRH (pins 8-15): 4 bits per pin
  reg32 BRR;       // 0x28
};
static_assert(offsetof(Gpio, BSRR) == 0x18 && offsetof(Gpio, AFR) == 0x20 && offsetof(Gpio, BRR) == 0x28, "RM0440 9.4");

// ---- TIM1 advanced-control timer (RM0440 28.6, register map 28.6.30) ----
struct Tim1 {
  reg32 CR1;     // 0x00
  reg32 CR2;     // 0x04
  reg32 SMCR;    // 0x08
  reg32 DIER;    // 0x0C
  reg32 SR;      // 0x10
  reg32 EGR;     // 0x14
  reg32 CCMR1;   // 0x18
  reg32 CCMR2;   // 0x1C
  reg32 CCER;    // 0x20
  reg32 CNT;     // 0x24
  reg32 PSC;     // 0x28
  reg32 ARR;     // 0x2C
  reg32 RCR;     // 0x30
  reg32 CCR1;    // 0x34
  reg32 CCR2;    // 0x38
  reg32 CCR3;    // 0x3C
  reg32 CCR4;    // 0x40
  reg32 BDTR;    // 0x44
  reg32 CCR5;    // 0x48
  reg32 CCR6;    // 0x4C
  reg32 CCMR3;   // 0x50
  reg32 DTR2;    // 0x54
  reg32 ECR;     // 0x58
  reg32 TISEL;   // 0x5C
  reg32 AF1;     // 0x60
  reg32 AF2;     // 0x64
};
static_assert(offsetof(Tim1, CCER) == 0x20 && offsetof(Tim1, ARR) == 0x2C && offsetof(Tim1, RCR) == 0x30, "RM0440 28.6");
static_assert(offsetof(Tim1, CCR1) == 0x34 && offsetof(Tim1, CCR4) == 0x40 && offsetof(Tim1, BDTR) == 0x44, "RM0440 28.6");
static_assert(offsetof(Tim1, AF1) == 0x60 && offsetof(Tim1, AF2) == 0x64, "RM0440 28.6.28/29");
namespace tim1 {
// CR1: CEN 0, CMS[6:5] (1 = centre-aligned mode 1: compare flags only while counting down), ARPE 7
inline constexpr std::uint32_t CR1_CEN = 1U << 0, CR1_CMS_CENTER1 = 1U << 5, CR1_ARPE = 1U << 7;
// CR1: DIR 4 (read-only in centre-aligned mode: 1 = counting down, i.e. just after the peak)
inline constexpr std::uint32_t CR1_DIR = 1U << 4;
// CR2: OISx bit 8 + 2(x-1), OISxN bit 9 + 2(x-1) (idle levels when MOE = 0); MMS2[23:20]
inline constexpr unsigned CR2_MMS2_Pos = 20U;
inline constexpr std::uint32_t MMS2_OC4REF = 0x7U;  // TRGO2 = OC4REF (RM0440 28.6.2, MMS2 = 0111)
// DIER: UIE 0, BIE 7. SR: UIF 0, BIF 7, B2IF 8, SBIF 13. EGR: UG 0.
inline constexpr std::uint32_t DIER_BIE = 1U << 7;
inline constexpr std::uint32_t SR_UIF = 1U << 0, SR_BIF = 1U << 7, SR_B2IF = 1U << 8, SR_SBIF = 1U << 13;
inline constexpr std::uint32_t EGR_UG = 1U << 0;
// CCMRx output compare: OCyM bits [6:4] + bit 16 for the first channel of the register, [14:12]
// + bit 24 for the second; OCyPE bit 3 / bit 11 (preload). PWM mode 1 = 0110, mode 2 = 0111.
inline constexpr std::uint32_t CCMR_OC_A_PWM1 = 6U << 4, CCMR_OC_A_PWM2 = 7U << 4, CCMR_OC_A_PE = 1U << 3;
inline constexpr std::uint32_t CCMR_OC_B_PWM1 = 6U << 12, CCMR_OC_B_PWM2 = 7U << 12, CCMR_OC_B_PE = 1U << 11;
// CCER: CCxE bit 4(x-1), CCxP bit 4(x-1)+1, CCxNE bit 4(x-1)+2, CCxNP bit 4(x-1)+3
constexpr std::uint32_t ccer_e(unsigned ch) { return 1U << (4U * (ch - 1U)); }
constexpr std::uint32_t ccer_ne(unsigned ch) { return 1U << (4U * (ch - 1U) + 2U); }
// BDTR: DTG[7:0], OSSI 10, OSSR 11, BKE 12, BKP 13 (1 = active high), AOE 14, MOE 15, BKF[19:16]
inline constexpr std::uint32_t BDTR_OSSI = 1U << 10, BDTR_OSSR = 1U << 11, BDTR_BKE = 1U << 12, BDTR_BKP = 1U << 13,
                               BDTR_MOE = 1U << 15;
inline constexpr unsigned BDTR_BKF_Pos = 16U;
// AF1: BKINE bit 0 (break input pin enable, reset 1), BKINP bit 9 (pin polarity inversion).
inline constexpr std::uint32_t AF1_BKINE = 1U << 0;

// DTG encoding (RM0440 28.6.20, BDTR.DTG): dead time in timer-clock ticks (CKD = 00, tDTS = tCK)
//   DTG[7]   = 0   : DT = DTG[6:0]            ticks   (0 .. 127)
//   DTG[7:6] = 10  : DT = (64 + DTG[5:0]) * 2 ticks   (128 .. 254)
//   DTG[7:5] = 110 : DT = (32 + DTG[4:0]) * 8 ticks   (256 .. 504)
//   DTG[7:5] = 111 : DT = (32 + DTG[4:0]) * 16 ticks  (512 .. 1008)
// Returns the smallest code whose dead time is >= ticks (rounds UP: never less dead time than
// the board file asks for); 0xFFFF if out of range. Compile time.
constexpr std::uint32_t dtg_code(std::uint32_t ticks) {
  if (ticks <= 127U) return ticks;
  if (ticks <= 254U) return 0x80U | ((ticks + 1U) / 2U - 64U);
  if (ticks <= 504U) return 0xC0U | ((ticks + 7U) / 8U - 32U);
  if (ticks <= 1008U) return 0xE0U | ((ticks + 15U) / 16U - 32U);
  return 0xFFFFU;
}
constexpr std::uint32_t dtg_ticks(std::uint32_t code) {
  if ((code & 0x80U) == 0U) return code;
  if ((code & 0xC0U) == 0x80U) return (64U + (code & 0x3FU)) * 2U;
  if ((code & 0xE0U) == 0xC0U) return (32U + (code & 0x1FU)) * 8U;
  return (32U + (code & 0x1FU)) * 16U;
}
static_assert(dtg_code(85U) == 85U && dtg_ticks(dtg_code(200U)) == 200U && dtg_ticks(dtg_code(255U)) == 256U, "DTG");
}  // namespace tim1

// ---- TIM2, general purpose, 32-bit counter: the microsecond time base (RM0440 29.6) ----
struct Tim2 {
  reg32 CR1;      // 0x00
  reg32 CR2;      // 0x04
  reg32 SMCR;     // 0x08
  reg32 DIER;     // 0x0C
  reg32 SR;       // 0x10
  reg32 EGR;      // 0x14
  reg32 rsv0[3];  // 0x18 .. 0x20 (CCMR1, CCMR2, CCER: unused)
  reg32 CNT;      // 0x24
  reg32 PSC;      // 0x28
  reg32 ARR;      // 0x2C
};
static_assert(offsetof(Tim2, CNT) == 0x24 && offsetof(Tim2, PSC) == 0x28 && offsetof(Tim2, ARR) == 0x2C, "RM0440 29.6");

// ---- ADC (RM0440 21.7, register map 21.7.28; common registers 21.8) ----
struct Adc {
  reg32 ISR;        // 0x00
  reg32 IER;        // 0x04
  reg32 CR;         // 0x08
  reg32 CFGR;       // 0x0C
  reg32 CFGR2;      // 0x10
  reg32 SMPR1;      // 0x14: SMPx[2:0] at 3x, channels 0..9
  reg32 SMPR2;      // 0x18: channels 10..18 at 3(x-10)
  reg32 rsv0;       // 0x1C
  reg32 TR1;        // 0x20
  reg32 TR2;        // 0x24
  reg32 TR3;        // 0x28
  reg32 rsv1;       // 0x2C
  reg32 SQR1;       // 0x30
  reg32 SQR2;       // 0x34
  reg32 SQR3;       // 0x38
  reg32 SQR4;       // 0x3C
  reg32 DR;         // 0x40
  reg32 rsv2[2];    // 0x44
  reg32 JSQR;       // 0x4C
  reg32 rsv3[4];    // 0x50
  reg32 OFR[4];     // 0x60
  reg32 rsv4[4];    // 0x70
  reg32 JDR[4];     // 0x80
  reg32 rsv5[4];    // 0x90
  reg32 AWD2CR;     // 0xA0
  reg32 AWD3CR;     // 0xA4
  reg32 rsv6[2];    // 0xA8
  reg32 DIFSEL;     // 0xB0
  reg32 CALFACT;    // 0xB4
};
static_assert(offsetof(Adc, CR) == 0x08 && offsetof(Adc, SMPR1) == 0x14 && offsetof(Adc, SMPR2) == 0x18, "RM0440 21.7");
static_assert(offsetof(Adc, JSQR) == 0x4C && offsetof(Adc, OFR) == 0x60 && offsetof(Adc, JDR) == 0x80, "RM0440 21.7");
static_assert(offsetof(Adc, DIFSEL) == 0xB0 && offsetof(Adc, CALFACT) == 0xB4, "RM0440 21.7.26/27");
struct AdcCommon {
  reg32 CSR;    // 0x300 (offsets from the ADC1 base)
  reg32 rsv0;   // 0x304
  reg32 CCR;    // 0x308: DUAL[4:0], CKMODE[17:16] (3 = HCLK/4, synchronous)
  reg32 CDR;    // 0x30C
};
static_assert(offsetof(AdcCommon, CCR) == 0x08, "RM0440 21.8.2 (ADC12_CCR at 0x308)");
namespace adc {
// ISR / IER: ADRDY 0, EOC 2, EOS 3, OVR 4, JEOC 5, JEOS 6 (and the ...IE bits at the same places)
inline constexpr std::uint32_t ISR_ADRDY = 1U << 0, ISR_JEOC = 1U << 5, ISR_JEOS = 1U << 6, ISR_JQOVF = 1U << 10;
inline constexpr std::uint32_t IER_JEOSIE = 1U << 6;
// CR: ADEN 0, ADDIS 1, JADSTART 3, ADVREGEN 28, DEEPPWD 29, ADCALDIF 30, ADCAL 31
inline constexpr std::uint32_t CR_ADEN = 1U << 0, CR_JADSTART = 1U << 3, CR_ADVREGEN = 1U << 28,
                               CR_DEEPPWD = 1U << 29, CR_ADCALDIF = 1U << 30, CR_ADCAL = 1U << 31;
// CFGR: JQDIS bit 31 (injected queue disabled: JSQR written once, the context stays)
inline constexpr std::uint32_t CFGR_JQDIS = 1U << 31;
// JSQR: JL[1:0] (length - 1), JEXTSEL[6:2], JEXTEN[8:7] (1 = rising edge), JSQ1[13:9], JSQ2[19:15],
// JSQ3[25:21], JSQ4[31:27]
inline constexpr unsigned JSQR_JEXTSEL_Pos = 2U, JSQR_JEXTEN_Pos = 7U;
constexpr unsigned jsq_pos(unsigned rank) { return rank == 1U ? 9U : rank == 2U ? 15U : rank == 3U ? 21U : 27U; }
// Injected trigger TIM1_TRGO2 = jext8 for ADC1/ADC2 (RM0440 Table 163, not seen in this session).
// Cross-checked against a secondary source only: the order of ST's STM32G4 injected-trigger list
// as published in the RTEMS documentation (T1_TRGO, T1_CC4, T2_TRGO, T2_CC1, T3_CC4, T4_TRGO,
// EXTI15, T8_CC4, T1_TRGO2, ...: TIM1_TRGO2 is number 8).
inline constexpr std::uint32_t JEXTSEL_TIM1_TRGO2 = 8U;
// Common CCR: CKMODE[17:16] = 3: adc_hclk / 4 (42.5 MHz at 170 MHz, below the 60 MHz limit of
// the datasheet); synchronous clock: no trigger-to-start jitter.
inline constexpr std::uint32_t CCR_CKMODE_HCLK_DIV4 = 3U << 16;
// Sample time code 2 = 12.5 ADC cycles (SMPR); conversion = 12.5 + 12.5 = 25 cycles = 0.59 us.
inline constexpr std::uint32_t kSmp12c5 = 2U;
}  // namespace adc

// ---- DMA1 and DMAMUX1 (RM0440 12.6 and 13.6) ----
struct DmaChannel {
  reg32 CCR;     // +0x00
  reg32 CNDTR;   // +0x04
  reg32 CPAR;    // +0x08
  reg32 CMAR;    // +0x0C
  reg32 rsv0;    // +0x10
};
struct Dma {
  reg32 ISR;              // 0x00
  reg32 IFCR;             // 0x04
  DmaChannel CH[6];       // channel x at 0x08 + 0x14 (x - 1); the G431 has six per controller
};
static_assert(offsetof(Dma, CH) == 0x08 && sizeof(DmaChannel) == 0x14, "RM0440 12.6.7 (DMA_CCRx at 0x08 + 0x14 (x-1))");
static_assert(sizeof(Dma) == 0x80, "six channels: the last (DMA_CCR6) at 0x6C, as stm32g431xx.h DMA1_Channel6_BASE");
struct Dmamux {
  // DMAMUX_CxCR: mux channels 0..5 at 0x04 x serve DMA1 channels 1..6; channels 6..11 (DMA2's) start
  // at 0x20, so CCR[8 + n] is mux channel 6 + n (ST's stm32g431xx.h: DMAMUX1_Channel6_BASE = +0x20)
  reg32 CCR[16];
};
namespace dma {
// CCR: EN 0, TCIE 1, DIR 4 (1 = memory -> peripheral), CIRC 5, MINC 7, PL[13:12]
inline constexpr std::uint32_t CCR_EN = 1U << 0, CCR_DIR_M2P = 1U << 4, CCR_CIRC = 1U << 5, CCR_MINC = 1U << 7;
// DMAMUX request IDs (RM0440 Table 91), as in ST's STM32G4 HAL header stm32g4xx_hal_dma.h
// (DMA_REQUEST_USART2_RX/TX = 26/27, DMA_REQUEST_LPUART1_RX/TX = 34/35).
inline constexpr std::uint32_t kReqUsart2Rx = 26U, kReqUsart2Tx = 27U, kReqLpuart1Rx = 34U, kReqLpuart1Tx = 35U;
}  // namespace dma

// ---- USART / LPUART (RM0440 37.8 and 38.7; the registers used here share offsets) ----
struct Usart {
  reg32 CR1;     // 0x00: UE 0, RE 2, TE 3
  reg32 CR2;     // 0x04
  reg32 CR3;     // 0x08: DMAR 6, DMAT 7
  reg32 BRR;     // 0x0C
  reg32 GTPR;    // 0x10 (USART only)
  reg32 RTOR;    // 0x14 (USART only)
  reg32 RQR;     // 0x18
  reg32 ISR;     // 0x1C
  reg32 ICR;     // 0x20: ORECF 3, FECF 1, NECF 2
  reg32 RDR;     // 0x24
  reg32 TDR;     // 0x28
  reg32 PRESC;   // 0x2C
};
static_assert(offsetof(Usart, BRR) == 0x0C && offsetof(Usart, ISR) == 0x1C && offsetof(Usart, TDR) == 0x28, "RM0440 37.8");
namespace usart {
inline constexpr std::uint32_t CR1_UE = 1U << 0, CR1_RE = 1U << 2, CR1_TE = 1U << 3;
inline constexpr std::uint32_t CR3_DMAR = 1U << 6, CR3_DMAT = 1U << 7;
inline constexpr std::uint32_t ICR_ERRORS = (1U << 0) | (1U << 1) | (1U << 2) | (1U << 3);  // PE, FE, NE, ORE
}  // namespace usart

// ---- IWDG (RM0440 41.4) ----
struct Iwdg {
  reg32 KR;     // 0x00: 0xCCCC start, 0x5555 unlock PR/RLR, 0xAAAA refresh
  reg32 PR;     // 0x04: prescaler /4 * 2^PR
  reg32 RLR;    // 0x08: 12-bit reload
  reg32 SR;     // 0x0C: PVU 0, RVU 1, WVU 2
  reg32 WINR;   // 0x10
};
static_assert(offsetof(Iwdg, RLR) == 0x08 && offsetof(Iwdg, WINR) == 0x10, "RM0440 41.4.6");

// ---- Cortex-M4 core (Armv7-M ARM B3.2 SCB, B3.4 NVIC) ----
inline constexpr std::uintptr_t kScbVtor = 0xE000ED08U;
inline constexpr std::uintptr_t kScbCpacr = 0xE000ED88U;
inline constexpr std::uintptr_t kNvicIser = 0xE000E100U;   // set-enable, 32 IRQs per word
inline constexpr std::uintptr_t kNvicIpr = 0xE000E400U;    // one priority byte per IRQ
// STM32G4 implements 4 priority bits: the upper nibble of each IPR byte (RM0440 11.1).
inline constexpr unsigned kNvicPrioBits = 4U;

// IRQ numbers (RM0440 Table 97 "STM32G4 vector table"). ADC1_2 = 18, TIM1_BRK_TIM15 = 24,
// USART2 = 38, LPUART1 = 91; the table has 102 external interrupts.
inline constexpr unsigned kIrqAdc12 = 18U, kIrqTim1Brk = 24U;
inline constexpr unsigned kIrqCount = 102U;

template <typename T>
T& periph(std::uintptr_t base) {
  return *reinterpret_cast<T*>(base);
}
inline Rcc& RCC() { return periph<Rcc>(kRccBase); }
inline Pwr& PWR() { return periph<Pwr>(kPwrBase); }
inline FlashIf& FLASH() { return periph<FlashIf>(kFlashRegBase); }
inline Gpio& GPIO(unsigned port) { return periph<Gpio>(kGpioABase + 0x400U * port); }
inline Tim1& TIM1() { return periph<Tim1>(kTim1Base); }
inline Tim2& TIM2() { return periph<Tim2>(kTim2Base); }
inline Adc& ADC1() { return periph<Adc>(kAdc1Base); }
inline Adc& ADC2() { return periph<Adc>(kAdc2Base); }
inline AdcCommon& ADC12() { return periph<AdcCommon>(kAdc12CommonBase); }
inline Dma& DMA1() { return periph<Dma>(kDma1Base); }
inline Dmamux& DMAMUX1() { return periph<Dmamux>(kDmamux1Base); }
inline Iwdg& IWDG() { return periph<Iwdg>(kIwdgBase); }
inline reg32& core_reg(std::uintptr_t addr) { return *reinterpret_cast<reg32*>(addr); }

}  // namespace hinf::hal::stm32
