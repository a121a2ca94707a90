/* OSAL on FreeRTOS (Cortex-A9 port, GCC/ARM_CA9) for the DE1-SoC HPS.
 *
 * All objects are created with the *Static APIs over caller storage; the kernel is
 * configured without a heap (FreeRTOSConfig.h: configSUPPORT_DYNAMIC_ALLOCATION 0).
 * Time: the kernel tick (1 kHz from the MPU private timer) is too coarse for loop
 * metrics, so bk_osal_now_ns() reads the Cortex-A9 global timer (64-bit, PERIPHCLK;
 * fw/port/hps/gtimer.h), which all cores share and which never wraps in practice.
 * The control tick: the FPGA tick timer raises f2h_irq0 → GIC; the ISR
 * (fw/port/freertos/hps_irq.c) calls bk_osal_event_signal_from_isr(), a task
 * notification that wakes the control task (highest priority) at the end of the ISR. */
#include <string.h>

#include "beearm/osal.h"

#include "gtimer.h"

static UBaseType_t rtos_prio(enum bk_osal_prio p)
{
    /* Leave the idle task and timer service below every runtime task. */
    return (UBaseType_t)(tskIDLE_PRIORITY + 1u + (UBaseType_t)p);
}

static TickType_t ticks(uint64_t ns)
{
    if (ns == BK_OSAL_FOREVER)
        return portMAX_DELAY;
    uint64_t t = (ns * configTICK_RATE_HZ + 999999999u) / 1000000000u; /* round up */
    return t >= portMAX_DELAY ? portMAX_DELAY - 1u : (TickType_t)t;
}

uint64_t bk_osal_now_ns(void)
{
    return bk_gtimer_ns();
}

void bk_osal_sleep_until(uint64_t deadline_ns)
{
    uint64_t now = bk_osal_now_ns();
    if (deadline_ns > now)
        vTaskDelay(ticks(deadline_ns - now));
}

static void task_wrapper(void *p)
{
    bk_osal_task_t *t = p;
    t->fn(t->arg);
    xSemaphoreGive(t->done);
    vTaskDelete(NULL); /* a FreeRTOS task must never return */
}

int bk_osal_task_start(bk_osal_task_t *task, const char *name, bk_osal_task_fn fn, void *arg,
                       enum bk_osal_prio prio, void *stack, size_t stack_bytes)
{
    if (!task || !fn || !stack || stack_bytes < configMINIMAL_STACK_SIZE * sizeof(StackType_t))
        return BK_OSAL_EARG;
    task->fn = fn;
    task->arg = arg;
    task->done = xSemaphoreCreateBinaryStatic(&task->done_buf);
    task->handle =
        xTaskCreateStatic(task_wrapper, name, (uint32_t)(stack_bytes / sizeof(StackType_t)), task,
                          rtos_prio(prio), (StackType_t *)stack, &task->tcb);
    return task->handle ? BK_OSAL_OK : BK_OSAL_ESYS;
}

int bk_osal_task_join(bk_osal_task_t *task)
{
    if (!task || !task->done)
        return BK_OSAL_EARG;
    return xSemaphoreTake(task->done, portMAX_DELAY) == pdTRUE ? BK_OSAL_OK : BK_OSAL_ESYS;
}

int bk_osal_mutex_init(bk_osal_mutex_t *m)
{
    if (!m)
        return BK_OSAL_EARG;
    m->handle = xSemaphoreCreateMutexStatic(&m->buf); /* mutexes inherit priority */
    return m->handle ? BK_OSAL_OK : BK_OSAL_ESYS;
}

void bk_osal_mutex_lock(bk_osal_mutex_t *m)
{
    xSemaphoreTake(m->handle, portMAX_DELAY);
}
void bk_osal_mutex_unlock(bk_osal_mutex_t *m)
{
    xSemaphoreGive(m->handle);
}

int bk_osal_queue_init(bk_osal_queue_t *q, void *storage, size_t item_size, size_t capacity)
{
    if (!q || !storage || item_size == 0 || capacity == 0)
        return BK_OSAL_EARG;
    q->handle = xQueueCreateStatic((UBaseType_t)capacity, (UBaseType_t)item_size, storage, &q->buf);
    return q->handle ? BK_OSAL_OK : BK_OSAL_ESYS;
}

int bk_osal_queue_send(bk_osal_queue_t *q, const void *item, uint64_t timeout_ns)
{
    (void)timeout_ns; /* as on POSIX: never block the producer (the control task) */
    return xQueueSend(q->handle, item, 0) == pdTRUE ? BK_OSAL_OK : BK_OSAL_EFULL;
}

int bk_osal_queue_recv(bk_osal_queue_t *q, void *item, uint64_t timeout_ns)
{
    return xQueueReceive(q->handle, item, ticks(timeout_ns)) == pdTRUE ? BK_OSAL_OK
                                                                       : BK_OSAL_ETIMEOUT;
}

int bk_osal_event_init(bk_osal_event_t *e)
{
    if (!e)
        return BK_OSAL_EARG;
    e->waiter = NULL;
    e->early = 0;
    return BK_OSAL_OK;
}

void bk_osal_event_signal(bk_osal_event_t *e)
{
    if (e->waiter)
        xTaskNotifyGive(e->waiter);
    else
        e->early++;
}

void bk_osal_event_signal_from_isr(bk_osal_event_t *e)
{
    BaseType_t woken = pdFALSE;
    if (e->waiter)
        vTaskNotifyGiveFromISR(e->waiter, &woken);
    else
        e->early++;
    portYIELD_FROM_ISR(woken);
}

int bk_osal_event_wait(bk_osal_event_t *e, uint64_t timeout_ns)
{
    if (!e->waiter)
        e->waiter = xTaskGetCurrentTaskHandle();
    uint32_t n = ulTaskNotifyTake(pdTRUE, ticks(timeout_ns)); /* clears the count: returns all */
    taskENTER_CRITICAL(); /* `early` is also written by the ISR before registration */
    n += e->early;
    e->early = 0;
    taskEXIT_CRITICAL();
    return n ? (int)n : BK_OSAL_ETIMEOUT;
}
