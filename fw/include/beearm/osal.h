/* beearm OS abstraction layer — the few RTOS services the firmware runtime uses.
 *
 * Two backends implement this header:
 *   fw/port/freertos/osal_freertos.c  FreeRTOS on the Cyclone V HPS (Cortex-A9 port):
 *                                     static tasks/mutexes/queues, the control tick is a
 *                                     task notification given from the FPGA tick IRQ.
 *   fw/port/posix/osal_posix.c        Linux (fw-host, the software-in-the-loop build):
 *                                     pthreads (SCHED_FIFO when permitted), absolute-deadline
 *                                     clock_nanosleep for paced mode; the tick is signalled
 *                                     by the plant link in lockstep mode.
 *
 * Rules that keep the control path deterministic on both:
 *   - no dynamic allocation: every object's storage is supplied by the caller (the
 *     bk_osal_*_t types are defined by the backend in osal_port.h, found on the include
 *     path of the backend);
 *   - priorities are symbolic (BK_PRIO_*); the control task is always the highest;
 *   - time is a monotonic 64-bit nanosecond count that never wraps in practice
 *     (584 years); it is only compared by subtraction;
 *   - timeouts are in nanoseconds; BK_OSAL_FOREVER waits indefinitely, 0 polls.
 *
 * Every function returns BK_OSAL_OK (0) or a negative BK_OSAL_E* code. */
#ifndef BEEARM_OSAL_H
#define BEEARM_OSAL_H

#include <stddef.h>
#include <stdint.h>

#include "osal_port.h" /* backend: bk_osal_task_t, bk_osal_mutex_t, bk_osal_queue_t, bk_osal_event_t */

#define BK_OSAL_FOREVER UINT64_MAX

enum bk_osal_status {
    BK_OSAL_OK = 0,
    BK_OSAL_ETIMEOUT = -1, /* nothing arrived before the timeout */
    BK_OSAL_EFULL = -2, /* queue full (the item was not enqueued) */
    BK_OSAL_EARG = -3, /* bad argument (NULL, zero size, stack too small) */
    BK_OSAL_ESYS = -4, /* the OS refused (out of OS resources, permission) */
};

/* Symbolic priorities, highest first.  Rate-monotonic: the 1–10 kHz control loop
 * pre-empts the link (host commands, telemetry) which pre-empts the supervisor's
 * housekeeping (fault reporting, table swaps are done by the control task itself at a
 * tick boundary). */
enum bk_osal_prio {
    BK_PRIO_CONTROL = 3,
    BK_PRIO_LINK = 2,
    BK_PRIO_SUPERVISOR = 1,
};

typedef void (*bk_osal_task_fn)(void *arg);

/* Start a task.  `stack` of `stack_bytes` is the task's stack on FreeRTOS (static
 * allocation); the POSIX backend uses it as the pthread stack when it is at least
 * PTHREAD_STACK_MIN, else lets the system allocate.  `name` must outlive the task. */
int bk_osal_task_start(bk_osal_task_t *task, const char *name, bk_osal_task_fn fn, void *arg,
                       enum bk_osal_prio prio, void *stack, size_t stack_bytes);
/* Wait for a task to return (POSIX: join; FreeRTOS: tasks never return, so this waits
 * until the task has signalled its exit through the task object). */
int bk_osal_task_join(bk_osal_task_t *task);

/* Monotonic time since an arbitrary origin, ns. */
uint64_t bk_osal_now_ns(void);
/* Sleep until the absolute monotonic time `deadline_ns` (no drift accumulation). */
void bk_osal_sleep_until(uint64_t deadline_ns);

/* Mutual exclusion with priority inheritance (both backends). */
int bk_osal_mutex_init(bk_osal_mutex_t *m);
void bk_osal_mutex_lock(bk_osal_mutex_t *m);
void bk_osal_mutex_unlock(bk_osal_mutex_t *m);

/* Fixed-size item queue over caller storage of capacity * item_size bytes. */
int bk_osal_queue_init(bk_osal_queue_t *q, void *storage, size_t item_size, size_t capacity);
int bk_osal_queue_send(bk_osal_queue_t *q, const void *item, uint64_t timeout_ns);
int bk_osal_queue_recv(bk_osal_queue_t *q, void *item, uint64_t timeout_ns);

/* Counting event: the control tick.  Signalled from the FPGA tick ISR (FreeRTOS) or by
 * the plant link / pacing timer (POSIX); the control task waits on it.  The count lets
 * the waiter detect ticks it missed (deadline overrun) instead of silently merging them. */
int bk_osal_event_init(bk_osal_event_t *e);
void bk_osal_event_signal(bk_osal_event_t *e); /* task context */
void bk_osal_event_signal_from_isr(bk_osal_event_t *e); /* interrupt context */
/* Wait for at least one signal; returns the number of signals consumed (≥ 1), or
 * BK_OSAL_ETIMEOUT. */
int bk_osal_event_wait(bk_osal_event_t *e, uint64_t timeout_ns);

#endif
