// The differential-drive robot's firmware on the Arduino Due (thesis Chapter 4): the twr
// core (firmware/core: `make -C firmware due` puts this sketch and the core in its src/
// into firmware/build/due/twr_due/, the folder to open in the Arduino IDE) wired to the Due.
//   Serial1 (pins 18 TX, 19 RX): the HC-05 Bluetooth module, 115200 baud
//   pins 6, 7: the left and right motors' PWM, the SAM3X's PWM channels 7 and 6 (PWML7 on
//     PC24, PWML6 on PC23) at 84 MHz / 4200 = 20 kHz, 4200 steps (the STM32's rate; the
//     Arduino core's analogWrite runs them at 1 kHz in 8 bits)
//   pins 8, 9: their directions
//   pins 22, 23 / 24, 25: the left / right encoders' channels A, B (interrupts on both edges)
//   SPI (the SPI header), pin 10 chip select: the MPU9250 (the core's driver: twr_mpu9250.c,
//     ±500 °/s, ±4 g; 1 MHz for its registers, MCK / 5 = 16.8 MHz for its sensors)
//   A0, A1: the motors' current sensors (12-bit, analogReadResolution(12))
//   the watchdog (WDT, on the 32 kHz slow clock): TWR_IWDG_MS, fed by the core's system task
//   GPBR0..3 (the backup registers a reset keeps): the fault handler's record
// It starts with the virtual twmr's numbers (twr_defaults.h: Table 4.1, the circle) and the
// streams every twmr build boots with.  setup() is the board's set-up; loop() is one pass of
// the core's main loop (twr_app_step), the one every board runs: the 1 ms reading, the 10 ms
// attitude and control, the link, the system task.
#include <Arduino.h>
#include <SPI.h>

extern "C" {
#include "src/twr_app.h"
#include "src/twr_link.h"
}

static const int PWM_PIN[2] = {6, 7}, PWM_CHANNEL[2] = {7, 6}, DIR_PIN[2] = {8, 9};
static const uint32_t PWM_PIO[2] = {PIO_PC24B_PWML7, PIO_PC23B_PWML6};
static const int ENC_A[2] = {22, 24}, ENC_B[2] = {23, 25};
static const int CS_PIN = 10, CURRENT_PIN[2] = {A0, A1};
static const uint32_t BAUD = 115200;
static const int32_t PWM_TOP = 4200;  // MCK / 20 kHz

static twr_app_t app;
static volatile int32_t enc[2];

// quadrature decoding: each edge of A or B moves the count by one, its sign from the phase
static void edge(int k)
{
    int a = digitalRead(ENC_A[k]), b = digitalRead(ENC_B[k]);
    static int last[2];
    int state = (a << 1) | b;
    static const int8_t step[16] = {0, -1, 1, 0, 1, 0, 0, -1, -1, 0, 0, 1, 0, 1, -1, 0};
    enc[k] += step[(last[k] << 2) | state];
    last[k] = state;
}
static void edge_left() { edge(0); }
static void edge_right() { edge(1); }

// the Arduino core calls it before anything else: the WDT's mode register takes one write
// after a reset, so it is set here, not disabled as the core's default does
void watchdogSetup(void)
{
    watchdogEnable(TWR_IWDG_MS);
}

// a fault: the bridges off, where it happened kept in the backup registers, a reset
extern "C" void twr_due_fault(uint32_t *frame)
{
    PWM->PWM_DIS = (1u << PWM_CHANNEL[0]) | (1u << PWM_CHANNEL[1]);
    for (int k = 0; k < 2; k++) digitalWrite(DIR_PIN[k], LOW);
    GPBR->SYS_GPBR[1] = frame[6];  // the stacked PC
    GPBR->SYS_GPBR[2] = frame[5];  // LR
    GPBR->SYS_GPBR[3] = SCB->CFSR;
    GPBR->SYS_GPBR[0] = TWR_FAULT_MAGIC;
    NVIC_SystemReset();
}
extern "C" __attribute__((naked)) void HardFault_Handler(void)
{
    __asm__ volatile("tst lr, #4\n ite eq\n mrseq r0, msp\n mrsne r0, psp\n b twr_due_fault\n");
}
extern "C" __attribute__((naked)) void MemManage_Handler(void) { __asm__ volatile("b HardFault_Handler\n"); }
extern "C" __attribute__((naked)) void BusFault_Handler(void) { __asm__ volatile("b HardFault_Handler\n"); }
extern "C" __attribute__((naked)) void UsageFault_Handler(void) { __asm__ volatile("b HardFault_Handler\n"); }

// the board interface (twr_board.h) over the Arduino core and the SAM3X's registers
static uint32_t b_micros(void *) { return micros(); }
static uint32_t b_cycles(void *) { return micros() * (F_CPU / 1000000u); }  // no DWT on the M3's core here
static void b_delay_us(void *, uint32_t us)
{
    delay(us / 1000u);
    delayMicroseconds(us % 1000u);
}
static size_t b_uart_read(void *, uint8_t *out, size_t cap)
{
    size_t n = 0;
    while (n < cap && Serial1.available() > 0) out[n++] = (uint8_t)Serial1.read();
    return n;
}
static void b_uart_hold(void *) {}
static void b_uart_kick(void *)
{
    uint8_t byte;
    while (Serial1.availableForWrite() > 0 && twr_device_tx_byte(&app.dev, &byte)) Serial1.write(byte);
}
// the Arduino core's Serial1 drops a byte its ring has no room for, and clears an overrun,
// without counting either: 0 here is "not counted" (the register-level build counts them)
static void b_uart_lost(void *, uint32_t lost[2]) { lost[0] = lost[1] = 0; }
static int b_spi(void *, uint32_t hz, uint8_t *buf, size_t n)
{
    SPI.beginTransaction(SPISettings(hz, MSBFIRST, SPI_MODE3));  // SCBR = MCK / hz, rounded up
    digitalWrite(CS_PIN, LOW);
    SPI.transfer(buf, n);
    digitalWrite(CS_PIN, HIGH);
    SPI.endTransaction();
    return 1;
}
static void b_encoders(void *, int32_t counts[2])
{
    noInterrupts();
    counts[0] = enc[0];
    counts[1] = enc[1];
    interrupts();
}
static void b_currents(void *, uint16_t adc[2])
{
    for (int k = 0; k < 2; k++) adc[k] = (uint16_t)analogRead(CURRENT_PIN[k]);
}
static int32_t b_pwm_top(void *) { return PWM_TOP; }
static void b_pwm(void *, int motor, int32_t counts)
{
    uint32_t mag = (uint32_t)(counts < 0 ? -counts : counts);
    digitalWrite(DIR_PIN[motor], counts < 0 ? HIGH : LOW);
    PWM->PWM_CH_NUM[PWM_CHANNEL[motor]].PWM_CDTYUPD = mag > (uint32_t)PWM_TOP ? (uint32_t)PWM_TOP : mag;
}
static void b_idle(void *) { b_uart_kick(0); }  // the UART has no TX interrupt here: keep it fed
static void b_feed(void *) { watchdogReset(); }
static uint8_t b_reset_cause(void *, twr_fault_record_t *record)
{
    uint32_t type = (RSTC->RSTC_SR >> 8) & 7u;  // RSTTYP
    uint8_t cause = type == 0 ? TWR_HELLO_RESET_CAUSE_POWER_ON : type == 1 ? TWR_HELLO_RESET_CAUSE_LOW_POWER
                    : type == 2 ? TWR_HELLO_RESET_CAUSE_WATCHDOG : type == 3 ? TWR_HELLO_RESET_CAUSE_SOFTWARE
                    : type == 4 ? TWR_HELLO_RESET_CAUSE_PIN : TWR_HELLO_RESET_CAUSE_UNKNOWN;
    if (GPBR->SYS_GPBR[0] == TWR_FAULT_MAGIC && type != 0) {
        record->magic = TWR_FAULT_MAGIC;
        record->pc = GPBR->SYS_GPBR[1];
        record->lr = GPBR->SYS_GPBR[2];
        record->cfsr = GPBR->SYS_GPBR[3];
        cause = TWR_HELLO_RESET_CAUSE_HARD_FAULT;
    }
    GPBR->SYS_GPBR[0] = 0;
    return cause;
}

static twr_board_t board;

// 20 kHz on the PWM peripheral, as ArduinoCore-sam's analogWrite configures these channels
// (left-aligned, CPOL 0, the duty in CDTY) but from MCK undivided
static void pwm_init(void)
{
    pmc_enable_periph_clk(ID_PWM);
    for (int k = 0; k < 2; k++) {
        PIO_Configure(PIOC, PIO_PERIPH_B, PWM_PIO[k], PIO_DEFAULT);
        PWMC_ConfigureChannel(PWM, PWM_CHANNEL[k], PWM_CMR_CPRE_MCK, 0, 0);
        PWMC_SetPeriod(PWM, PWM_CHANNEL[k], PWM_TOP);
        PWMC_SetDutyCycle(PWM, PWM_CHANNEL[k], 0);
        PWMC_EnableChannel(PWM, PWM_CHANNEL[k]);
    }
}

void setup()
{
    Serial1.begin(BAUD);
    analogReadResolution(12);
    pwm_init();
    for (int k = 0; k < 2; k++) {
        pinMode(DIR_PIN[k], OUTPUT);
        pinMode(ENC_A[k], INPUT_PULLUP);
        pinMode(ENC_B[k], INPUT_PULLUP);
    }
    attachInterrupt(digitalPinToInterrupt(ENC_A[0]), edge_left, CHANGE);
    attachInterrupt(digitalPinToInterrupt(ENC_B[0]), edge_left, CHANGE);
    attachInterrupt(digitalPinToInterrupt(ENC_A[1]), edge_right, CHANGE);
    attachInterrupt(digitalPinToInterrupt(ENC_B[1]), edge_right, CHANGE);
    pinMode(CS_PIN, OUTPUT);
    digitalWrite(CS_PIN, HIGH);
    SPI.begin();
    SCB->SHCSR |= SCB_SHCSR_USGFAULTENA_Msk | SCB_SHCSR_BUSFAULTENA_Msk | SCB_SHCSR_MEMFAULTENA_Msk;
    board.cpu_hz = F_CPU;
    bool crystal = (PMC->CKGR_MOR & CKGR_MOR_MOSCSEL) != 0, pll = (PMC->PMC_MCKR & PMC_MCKR_CSS_Msk) == PMC_MCKR_CSS_PLLA_CLK;
    board.clock = pll ? (crystal ? TWR_HELLO_CLOCK_CRYSTAL_PLL : TWR_HELLO_CLOCK_INTERNAL_PLL)
                      : (crystal ? TWR_HELLO_CLOCK_CRYSTAL : TWR_HELLO_CLOCK_INTERNAL_RC);
    board.micros = b_micros;
    board.cycles = b_cycles;
    board.delay_us = b_delay_us;
    board.uart_read = b_uart_read;
    board.uart_hold = b_uart_hold;
    board.uart_kick = b_uart_kick;
    board.uart_lost = b_uart_lost;
    board.spi = b_spi;
    board.encoders = b_encoders;
    board.currents = b_currents;
    board.pwm_top = b_pwm_top;
    board.pwm = b_pwm;
    board.idle = b_idle;
    board.feed = b_feed;
    board.reset_cause = b_reset_cause;
    // the core's image: its checks (the reset's cause, the MPU9250's start, the current
    // sensors' zero with the bridges off), the twmr's program and streams, hello
    twr_app_init(&app, &board, TWR_HELLO_ROBOT_TWMR, TWR_HELLO_BOARD_ARDUINO_DUE, 0);
}

void loop()
{
    twr_app_step(&app);
}
