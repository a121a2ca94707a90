/* OSAL for the kernel-less image of the control path (fw/port/hps/main_baremetal.c).
 *
 * The bare-metal image is a super-loop: it polls the FPGA tick and the UART in one
 * context, so there are no tasks to start (bk_osal_task_start reports ESYS), mutexes
 * cannot contend (they only count nesting, to catch a missing unlock in tests of the
 * image), queues are ring buffers and events are counters.  Time comes from the
 * Cortex-A9 global timer as on FreeRTOS (fw/port/hps/gtimer.h). */
#include <string.h>

#include "beearm/osal.h"

#include "gtimer.h"

uint64_t bk_osal_now_ns(void)
{
    return bk_gtimer_ns();
}

void bk_osal_sleep_until(uint64_t deadline_ns)
{
    while (bk_osal_now_ns() < deadline_ns) {
    }
}

int bk_osal_task_start(bk_osal_task_t *task, const char *name, bk_osal_task_fn fn, void *arg,
                       enum bk_osal_prio prio, void *stack, size_t stack_bytes)
{
    (void)task, (void)name, (void)fn, (void)arg, (void)prio, (void)stack, (void)stack_bytes;
    return BK_OSAL_ESYS;
}

int bk_osal_task_join(bk_osal_task_t *task)
{
    (void)task;
    return BK_OSAL_ESYS;
}

int bk_osal_mutex_init(bk_osal_mutex_t *m)
{
    if (!m)
        return BK_OSAL_EARG;
    m->depth = 0;
    return BK_OSAL_OK;
}

void bk_osal_mutex_lock(bk_osal_mutex_t *m)
{
    m->depth++;
}
void bk_osal_mutex_unlock(bk_osal_mutex_t *m)
{
    m->depth--;
}

int bk_osal_queue_init(bk_osal_queue_t *q, void *storage, size_t item_size, size_t capacity)
{
    if (!q || !storage || item_size == 0 || capacity == 0)
        return BK_OSAL_EARG;
    q->storage = storage;
    q->item_size = item_size;
    q->capacity = capacity;
    q->head = q->count = 0;
    return BK_OSAL_OK;
}

int bk_osal_queue_send(bk_osal_queue_t *q, const void *item, uint64_t timeout_ns)
{
    (void)timeout_ns;
    if (q->count == q->capacity)
        return BK_OSAL_EFULL;
    memcpy(q->storage + ((q->head + q->count) % q->capacity) * q->item_size, item, q->item_size);
    q->count++;
    return BK_OSAL_OK;
}

int bk_osal_queue_recv(bk_osal_queue_t *q, void *item, uint64_t timeout_ns)
{
    (void)timeout_ns; /* nothing else can fill it while we wait: never block */
    if (q->count == 0)
        return BK_OSAL_ETIMEOUT;
    memcpy(item, q->storage + q->head * q->item_size, q->item_size);
    q->head = (q->head + 1) % q->capacity;
    q->count--;
    return BK_OSAL_OK;
}

int bk_osal_event_init(bk_osal_event_t *e)
{
    if (!e)
        return BK_OSAL_EARG;
    e->pending = 0;
    return BK_OSAL_OK;
}

void bk_osal_event_signal(bk_osal_event_t *e)
{
    e->pending++;
}
void bk_osal_event_signal_from_isr(bk_osal_event_t *e)
{
    e->pending++;
}

int bk_osal_event_wait(bk_osal_event_t *e, uint64_t timeout_ns)
{
    uint64_t end = timeout_ns == BK_OSAL_FOREVER ? UINT64_MAX : bk_osal_now_ns() + timeout_ns;
    while (e->pending == 0) {
        if (bk_osal_now_ns() >= end)
            return BK_OSAL_ETIMEOUT;
    }
    uint32_t n = e->pending;
    e->pending = 0;
    return (int)n;
}
