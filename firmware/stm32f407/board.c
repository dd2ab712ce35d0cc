/* The STM32F407 board: 168 MHz from the 8 MHz crystal, SysTick at the gyro task's 125 µs,
 * USART1 with interrupt ring buffers (the Bluetooth module), TIM1's PWM at 20 kHz, TIM2
 * and TIM4 as quadrature encoders, the MPU9250 on SPI1, the current sensors on ADC1.
 * Register level, RM0090; every wait on the hardware has a bound.
 *
 * The same image boots in QEMU's STM32F4 (-M netduinoplus2), which models no RCC: its
 * registers read 0 where a real chip's HSI is on and ready from reset (HSIRDY).  The board
 * then takes the emulator's fixed core clock (168 MHz; 120 MHz on the Cortex-M3 of its
 * STM32F205 machine, -M netduino2, which runs the Due's core through this layer), reads no unique id (QEMU maps none),
 * counts cycles with SysTick (its DWT is not modelled), sends each queued byte at once
 * (its USART is synchronous: TXE is always set and raises no interrupt) and takes the ADC's
 * value without waiting for an EOC that QEMU never sets. */
#include "board.h"

#include "regs.h"

#ifndef HSE_HZ
#define HSE_HZ 8000000u  /* the board's crystal; build with -DHSE_HZ=25000000u for a 25 MHz one */
#endif
#define PLLM (HSE_HZ / 1000000u)  /* the PLL's input at 1 MHz, what N 336 / P 2 take to 168 MHz */
#define SPIN 100000u  /* bound of every busy wait on a flag [iterations] */

#define EMULATOR_HZ 168000000u     /* QEMU's netduinoplus2 (Cortex-M4F): the core's clock, fixed */
#define EMULATOR_M3_HZ 120000000u  /* its netduino2 (an STM32F205, Cortex-M3) */
#define SCB_CPUID (*(volatile const uint32_t *)0xE000ED00u)

uint32_t board_clock_hz = 16000000u;  /* HSI until the PLL runs */
int board_emulated;                   /* QEMU, told by its RCC (see above) */
static volatile uint32_t ticks;       /* SysTick interrupts since boot, 125 µs each */

/* ---------------------------------------------------------------- clock */

static int wait_set(volatile uint32_t *reg, uint32_t mask)
{
    for (uint32_t n = 0; n < SPIN; n++)
        if (*reg & mask) return 1;
    return 0;
}

static void clock_init(void)
{
    if (!(RCC_CR & (1u << 1))) {  /* no HSIRDY: no RCC at all, the emulator */
        board_emulated = 1;  /* the part number tells QEMU's two STM32 machines apart */
        board_clock_hz = ((SCB_CPUID >> 4) & 0xFFFu) == 0xC23u ? EMULATOR_M3_HZ : EMULATOR_HZ;
        return;
    }
    RCC_CR |= 1u << 16;  /* HSE on */
    if (!wait_set(&RCC_CR, 1u << 17)) return;  /* no crystal: stay on the 16 MHz HSI */
    FLASH_ACR = (1u << 8) | (1u << 9) | (1u << 10) | 5u;  /* prefetch, caches, 5 wait states */
    /* PLL: HSE / M (1 MHz) * N 336 / P 2 = 168 MHz, / Q 7 = 48 MHz */
    RCC_PLLCFGR = PLLM | (336u << 6) | (0u << 16) | (1u << 22) | (7u << 24);
    RCC_CFGR = (0x5u << 10) | (0x4u << 13);  /* APB1 = HCLK / 4 (42 MHz), APB2 = HCLK / 2 (84 MHz) */
    RCC_CR |= 1u << 24;  /* PLL on */
    if (!wait_set(&RCC_CR, 1u << 25)) return;
    RCC_CFGR = (RCC_CFGR & ~3u) | 2u;  /* SYSCLK = PLL */
    for (uint32_t n = 0; n < SPIN && ((RCC_CFGR >> 2) & 3u) != 2u; n++) {
    }
    if (((RCC_CFGR >> 2) & 3u) == 2u) board_clock_hz = 168000000u;
}

static uint32_t apb1_hz(void) { return board_clock_hz == 168000000u ? 42000000u : board_clock_hz; }
static uint32_t apb2_hz(void) { return board_clock_hz == 168000000u ? 84000000u : board_clock_hz; }

uint32_t board_serial(void)
{
    volatile const uint32_t *uid = (volatile const uint32_t *)0x1FFF7A10u;  /* 96-bit unique id */
    return board_emulated ? 0u : uid[0] ^ uid[1] ^ uid[2];
}

static void pin_af(int port, int pin, uint32_t af)
{
    GPIO_MODER(port) = (GPIO_MODER(port) & ~(3u << (2 * pin))) | (2u << (2 * pin));
    GPIO_OSPEEDR(port) |= 3u << (2 * pin);
    uint32_t shift = 4u * (uint32_t)(pin & 7);
    GPIO_AFR(port, pin) = (GPIO_AFR(port, pin) & ~(0xFu << shift)) | (af << shift);
}

static void pin_out(int port, int pin)
{
    GPIO_MODER(port) = (GPIO_MODER(port) & ~(3u << (2 * pin))) | (1u << (2 * pin));
}

static void pin_analog(int port, int pin)
{
    GPIO_MODER(port) |= 3u << (2 * pin);
}

static void pin_write(int port, int pin, int high)
{
    GPIO_BSRR(port) = high ? 1u << pin : 1u << (pin + 16);
}

/* ---------------------------------------------------------------- time */

void systick_handler(void)
{
    ticks++;
}

uint32_t board_ticks(void)
{
    return ticks;
}

uint32_t board_micros(void)
{
    uint32_t t0, v;
    do {  /* a tick between the two reads: read again */
        t0 = ticks;
        v = SYST_CVR;
    } while (t0 != ticks);
    uint32_t reload = SYST_RVR + 1u;
    return t0 * BOARD_TICK_US + (uint32_t)((uint64_t)(reload - 1u - v) * BOARD_TICK_US / reload);
}

uint32_t board_cycles(void)
{
    if (!board_emulated) return DWT_CYCCNT;
    uint32_t t0, v;  /* SysTick counts core cycles down from its reload, once per tick */
    do {
        t0 = ticks;
        v = SYST_CVR;
    } while (t0 != ticks);
    return t0 * (SYST_RVR + 1u) + (SYST_RVR - v);
}

/* ---------------------------------------------------------------- UART */

#define RX_RING 512u
typedef struct {  /* a receive ring: the interrupt puts, the main loop takes */
    volatile uint8_t buf[RX_RING];
    volatile uint16_t head, tail;
} ring_t;
static ring_t rx, pil_rx;  /* USART1's; USART2's (the PIL image's plant link) */
static volatile uint32_t rx_overruns;
static board_tx_source_t tx_source;

static void ring_received(ring_t *r, uint32_t usart)
{
    if (!(USART_SR(usart) & (USART_SR_RXNE | USART_SR_ORE))) return;
    uint8_t b = (uint8_t)USART_DR(usart);
    uint16_t next = (uint16_t)((r->head + 1u) % RX_RING);
    if (next != r->tail) {
        r->buf[r->head] = b;
        r->head = next;
    } else {
        rx_overruns++;
    }
}

static size_t ring_take(ring_t *r, uint8_t *out, size_t cap)
{
    size_t n = 0;
    while (n < cap && r->tail != r->head) {
        out[n++] = r->buf[r->tail];
        r->tail = (uint16_t)((r->tail + 1u) % RX_RING);
    }
    return n;
}

void usart1_handler(void)
{
    ring_received(&rx, USART1);
    if ((USART_SR(USART1) & USART_SR_TXE) && (USART_CR1(USART1) & USART_CR1_TXEIE)) {
        uint8_t b;
        if (tx_source != 0 && tx_source(&b)) USART_DR(USART1) = b;
        else USART_CR1(USART1) &= ~USART_CR1_TXEIE;  /* nothing left: until board_uart_kick */
    }
}

size_t board_uart_read(uint8_t *out, size_t cap)
{
    return ring_take(&rx, out, cap);
}

void board_uart_kick(board_tx_source_t source)
{
    tx_source = source;
    if (board_emulated) {  /* a synchronous USART: every byte goes out as it is written */
        uint8_t b;
        while (source(&b)) USART_DR(USART1) = b;
        return;
    }
    USART_CR1(USART1) |= USART_CR1_TXEIE;
}

void board_uart_hold(void)
{
    USART_CR1(USART1) &= ~USART_CR1_TXEIE;  /* the queue is the main loop's for a while */
}

static void uart_init(uint32_t baud)
{
    RCC_APB2ENR |= 1u << 4;  /* USART1 */
    pin_af(PA, 9, 7);        /* TX */
    pin_af(PA, 10, 7);       /* RX */
    USART_BRR(USART1) = (apb2_hz() + baud / 2u) / baud;
    USART_CR1(USART1) = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE;
    NVIC_ISER(USART1_IRQ / 32) = 1u << (USART1_IRQ % 32);
}

/* USART2: the PIL image's plant link (PA2 TX, PA3 RX); its own ring, blocking sends */
void usart2_handler(void)
{
    ring_received(&pil_rx, USART2);
}

void board_pil_init(uint32_t baud)
{
    RCC_APB1ENR |= 1u << 17;  /* USART2 */
    pin_af(PA, 2, 7);
    pin_af(PA, 3, 7);
    USART_BRR(USART2) = (apb1_hz() + baud / 2u) / baud;
    USART_CR1(USART2) = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE;
    NVIC_ISER(USART2_IRQ / 32) = 1u << (USART2_IRQ % 32);
    /* the PC's ticks are the clock: SysTick only counts the cycles, an interrupt each 2^24 */
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0;
}

size_t board_pil_read(uint8_t *out, size_t cap)
{
    return ring_take(&pil_rx, out, cap);
}

void board_pil_write(const uint8_t *data, size_t n)
{
    for (size_t k = 0; k < n; k++) {
        if (!wait_set(&USART_SR(USART2), USART_SR_TXE)) return;
        USART_DR(USART2) = data[k];
    }
}

/* ---------------------------------------------------------------- PWM, encoders */

static void pwm_init(void)
{
    RCC_APB2ENR |= 1u << 0;  /* TIM1: APB2 x 2 = 168 MHz */
    pin_af(PE, 9, 1);        /* TIM1_CH1: left motor */
    pin_af(PE, 11, 1);       /* TIM1_CH2: right motor */
    pin_out(PE, 7);          /* left direction */
    pin_out(PE, 8);          /* right direction */
    TIM_PSC(TIM1) = 0;
    TIM_ARR(TIM1) = 2u * apb2_hz() / BOARD_PWM_HZ - 1u;
    TIM_CCMR1(TIM1) = (6u << 4) | (1u << 3) | (6u << 12) | (1u << 11);  /* PWM mode 1, preload */
    TIM_CCER(TIM1) = (1u << 0) | (1u << 4);
    TIM_BDTR(TIM1) = 1u << 15;  /* main output enable */
    TIM_EGR(TIM1) = 1u;
    TIM_CR1(TIM1) = (1u << 7) | 1u;
}

int32_t board_pwm_top(void)
{
    return (int32_t)(2u * apb2_hz() / BOARD_PWM_HZ);  /* TIM1's ARR + 1, as pwm_init set it */
}

void board_pwm(int motor, int32_t counts)
{
    int32_t top = board_pwm_top();
    uint32_t mag = (uint32_t)(counts < 0 ? -counts : counts);
    if (mag > (uint32_t)top) mag = (uint32_t)top;
    pin_write(PE, motor == 0 ? 7 : 8, counts < 0);
    if (motor == 0) TIM_CCR1(TIM1) = mag;
    else TIM_CCR2(TIM1) = mag;
}

static void encoder_init(uint32_t tim)
{
    TIM_SMCR(tim) = 3u;                     /* encoder mode 3: both edges of both channels */
    TIM_CCMR1(tim) = (1u << 0) | (1u << 8) | (3u << 4) | (3u << 12);  /* TI1, TI2, filtered */
    TIM_ARR(tim) = 0xFFFFu;
    TIM_CR1(tim) = 1u;
}

static uint16_t enc_last[2];
static int32_t enc_count[2];

void board_encoders(int32_t counts[2])
{
    /* 16-bit hardware counters, extended: each read adds the signed step since the last */
    uint16_t now[2] = {(uint16_t)TIM_CNT(TIM2), (uint16_t)TIM_CNT(TIM4)};
    for (int k = 0; k < 2; k++) {
        enc_count[k] += (int16_t)(uint16_t)(now[k] - enc_last[k]);
        enc_last[k] = now[k];
        counts[k] = enc_count[k];
    }
}

/* ---------------------------------------------------------------- SPI: the MPU9250 */

static int spi_xfer(uint8_t out, uint8_t *in)
{
    if (!wait_set(&SPI_SR(SPI1), SPI_SR_TXE)) return 0;
    SPI_DR(SPI1) = out;
    if (!wait_set(&SPI_SR(SPI1), SPI_SR_RXNE)) return 0;
    *in = (uint8_t)SPI_DR(SPI1);
    return 1;
}

static int mpu_transfer(uint8_t reg, uint8_t *data, size_t n, int read)
{
    uint8_t dummy;
    int ok = 1;
    pin_write(PA, 4, 0);  /* chip select */
    ok &= spi_xfer((uint8_t)(reg | (read ? 0x80u : 0u)), &dummy);
    for (size_t k = 0; k < n && ok; k++) ok &= spi_xfer(read ? 0 : data[k], read ? &data[k] : &dummy);
    pin_write(PA, 4, 1);
    return ok;
}

static int mpu_write(uint8_t reg, uint8_t value)
{
    return mpu_transfer(reg, &value, 1, 0);
}

int board_imu(int16_t gyro[3], int16_t accel[3])
{
    uint8_t b[14];  /* ACCEL_XOUT_H .. GYRO_ZOUT_L, big-endian */
    if (!mpu_transfer(0x3B, b, sizeof b, 1)) return 0;
    for (int k = 0; k < 3; k++) {
        accel[k] = (int16_t)((b[2 * k] << 8) | b[2 * k + 1]);
        gyro[k] = (int16_t)((b[8 + 2 * k] << 8) | b[9 + 2 * k]);
    }
    return 1;
}

static void imu_init(unsigned gyro_fs_dps)
{
    RCC_APB2ENR |= 1u << 12;  /* SPI1 */
    pin_af(PA, 5, 5);         /* SCK */
    pin_af(PA, 6, 5);         /* MISO */
    pin_af(PA, 7, 5);         /* MOSI */
    pin_out(PA, 4);           /* CS */
    pin_write(PA, 4, 1);
    /* master, 84 MHz / 128 = 656 kHz (the MPU9250's registers take up to 1 MHz), mode 3 */
    SPI_CR1(SPI1) = (1u << 2) | (6u << 3) | (1u << 8) | (1u << 9) | (1u << 1) | (1u << 0);
    SPI_CR1(SPI1) |= 1u << 6;
    mpu_write(0x6B, 0x01);  /* PWR_MGMT_1: the gyro's PLL */
    mpu_write(0x6A, 0x10);  /* USER_CTRL: SPI only */
    mpu_write(0x1A, 0x01);  /* CONFIG: gyro DLPF 184 Hz */
    uint8_t fs = gyro_fs_dps >= 2000 ? 3 : gyro_fs_dps >= 1000 ? 2 : gyro_fs_dps >= 500 ? 1 : 0;
    mpu_write(0x1B, (uint8_t)(fs << 3));  /* GYRO_CONFIG */
    mpu_write(0x1C, 0x08);  /* ACCEL_CONFIG: ±4 g */
    mpu_write(0x1D, 0x01);  /* ACCEL_CONFIG2: DLPF 184 Hz */
    /* the sensor registers take up to 20 MHz: 84 MHz / 8 = 10.5 MHz for the reads, so the
     * 125 us gyro task's 15 bytes take 11 us instead of 183 us (BR changes with SPE off) */
    SPI_CR1(SPI1) &= ~(1u << 6);
    SPI_CR1(SPI1) = (SPI_CR1(SPI1) & ~(7u << 3)) | (2u << 3);
    SPI_CR1(SPI1) |= 1u << 6;
}

/* ---------------------------------------------------------------- ADC: current sensors */

static uint16_t adc_read(uint32_t channel)
{
    ADC_SQR3(ADC1) = channel;
    ADC_CR2(ADC1) |= 1u << 30;  /* start */
    if (board_emulated) return (uint16_t)ADC_DR(ADC1);  /* QEMU sets no EOC: DR holds a value */
    if (!wait_set(&ADC_SR(ADC1), 1u << 1)) return 2048;  /* no conversion: read as 0 A */
    return (uint16_t)ADC_DR(ADC1);
}

void board_currents(uint16_t adc[2])
{
    adc[0] = adc_read(10);  /* PC0 */
    adc[1] = adc_read(11);  /* PC1 */
}

static void adc_init(void)
{
    RCC_APB2ENR |= 1u << 8;  /* ADC1 */
    pin_analog(PC, 0);
    pin_analog(PC, 1);
    ADC_CCR = 1u << 16;      /* ADCCLK = APB2 / 4 = 21 MHz */
    ADC_SMPR1(ADC1) = (4u << 0) | (4u << 3);  /* 84 cycles on channels 10, 11 */
    ADC_SQR1(ADC1) = 0;      /* one conversion */
    ADC_CR2(ADC1) = 1u;      /* on */
}

/* ---------------------------------------------------------------- all of it */

void board_init(uint32_t baud, unsigned gyro_fs_dps)
{
    clock_init();
    RCC_AHB1ENR |= 0x1Fu;    /* GPIO A..E */
    RCC_APB1ENR |= (1u << 0) | (1u << 2);  /* TIM2, TIM4 */
    pin_af(PA, 15, 1);       /* TIM2_CH1: left encoder A */
    pin_af(PB, 3, 1);        /* TIM2_CH2: left encoder B */
    pin_af(PD, 12, 2);       /* TIM4_CH1: right encoder A */
    pin_af(PD, 13, 2);       /* TIM4_CH2: right encoder B */
    encoder_init(TIM2);
    encoder_init(TIM4);
    pwm_init();
    adc_init();
    imu_init(gyro_fs_dps);
    uart_init(baud);
    DEMCR |= 1u << 24;       /* the cycle counter, for the tasks' execution times */
    DWT_CTRL |= 1u;
    SYST_RVR = board_clock_hz / (1000000u / BOARD_TICK_US) - 1u;
    SYST_CVR = 0;
    SYST_CSR = 7u;           /* processor clock, interrupt, on */
}
