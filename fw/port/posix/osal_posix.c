/* OSAL on POSIX threads — the backend of fw-host (software-in-the-loop on Linux).
 *
 * Time: CLOCK_MONOTONIC; condition variables are created with CLOCK_MONOTONIC too, so a
 * wall-clock step (NTP) can never stretch a timeout.  Sleeping uses clock_nanosleep
 * with TIMER_ABSTIME, which is what makes the paced loop drift-free: the next deadline
 * is the last deadline plus the period, not "now + period".
 *
 * Priorities: SCHED_FIFO with priorities above the default when the process may use
 * them (root or CAP_SYS_NICE); otherwise the threads run SCHED_OTHER and fw-host says
 * so at start-up — the loop still runs, it just is not real-time.  Linux without
 * PREEMPT_RT is not a real-time OS either way: timing figures from fw-host are SIL
 * figures, not board figures. */
#define _GNU_SOURCE
#include <errno.h>
#include <limits.h>
#include <string.h>
#include <time.h>

#include "beearm/osal.h"

static int sched_fifo_ok = 1;

int bk_osal_posix_realtime(void);
int bk_osal_posix_realtime(void)
{
    return sched_fifo_ok;
}

static void to_timespec(uint64_t ns, struct timespec *ts)
{
    ts->tv_sec = (time_t)(ns / 1000000000u);
    ts->tv_nsec = (long)(ns % 1000000000u);
}

uint64_t bk_osal_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

void bk_osal_sleep_until(uint64_t deadline_ns)
{
    struct timespec ts;
    to_timespec(deadline_ns, &ts);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
    }
}

/* Absolute CLOCK_MONOTONIC deadline for a relative timeout; saturates instead of
 * wrapping for huge timeouts. */
static struct timespec deadline_after(uint64_t timeout_ns)
{
    uint64_t now = bk_osal_now_ns();
    uint64_t t = (timeout_ns > UINT64_MAX - now) ? UINT64_MAX / 2 : now + timeout_ns;
    struct timespec ts;
    to_timespec(t, &ts);
    return ts;
}

static int cond_init_monotonic(pthread_cond_t *c)
{
    pthread_condattr_t a;
    if (pthread_condattr_init(&a) != 0)
        return BK_OSAL_ESYS;
    pthread_condattr_setclock(&a, CLOCK_MONOTONIC);
    int rc = pthread_cond_init(c, &a);
    pthread_condattr_destroy(&a);
    return rc == 0 ? BK_OSAL_OK : BK_OSAL_ESYS;
}

struct trampoline {
    bk_osal_task_fn fn;
    void *arg;
};

static void *task_entry(void *p)
{
    struct trampoline t = *(struct trampoline *)p;
    t.fn(t.arg);
    return NULL;
}

/* Trampolines live in a small static pool: no malloc, and the runtime starts a fixed
 * handful of tasks. */
#define MAX_TASKS 16
static struct trampoline trampolines[MAX_TASKS];
static unsigned n_trampolines;
static pthread_mutex_t trampoline_lock = PTHREAD_MUTEX_INITIALIZER;

int bk_osal_task_start(bk_osal_task_t *task, const char *name, bk_osal_task_fn fn, void *arg,
                       enum bk_osal_prio prio, void *stack, size_t stack_bytes)
{
    if (!task || !fn)
        return BK_OSAL_EARG;
    pthread_mutex_lock(&trampoline_lock);
    if (n_trampolines >= MAX_TASKS) {
        pthread_mutex_unlock(&trampoline_lock);
        return BK_OSAL_ESYS;
    }
    struct trampoline *t = &trampolines[n_trampolines++];
    pthread_mutex_unlock(&trampoline_lock);
    t->fn = fn;
    t->arg = arg;

    pthread_attr_t attr;
    pthread_attr_init(&attr);
    if (stack && stack_bytes >= (size_t)PTHREAD_STACK_MIN)
        pthread_attr_setstack(&attr, stack, stack_bytes);
    int rc = EPERM;
    if (sched_fifo_ok) {
        struct sched_param sp;
        memset(&sp, 0, sizeof sp);
        sp.sched_priority = sched_get_priority_min(SCHED_FIFO) + 10 + (int)prio;
        pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
        pthread_attr_setschedpolicy(&attr, SCHED_FIFO);
        pthread_attr_setschedparam(&attr, &sp);
        rc = pthread_create(&task->thread, &attr, task_entry, t);
    }
    if (rc == EPERM) { /* not privileged: same threads, ordinary scheduling */
        sched_fifo_ok = 0;
        pthread_attr_setinheritsched(&attr, PTHREAD_INHERIT_SCHED);
        rc = pthread_create(&task->thread, &attr, task_entry, t);
    }
    pthread_attr_destroy(&attr);
    if (rc != 0)
        return BK_OSAL_ESYS;
    if (name)
        pthread_setname_np(task->thread, name);
    task->started = 1;
    return BK_OSAL_OK;
}

int bk_osal_task_join(bk_osal_task_t *task)
{
    if (!task || !task->started)
        return BK_OSAL_EARG;
    task->started = 0;
    return pthread_join(task->thread, NULL) == 0 ? BK_OSAL_OK : BK_OSAL_ESYS;
}

int bk_osal_mutex_init(bk_osal_mutex_t *m)
{
    if (!m)
        return BK_OSAL_EARG;
    pthread_mutexattr_t a;
    pthread_mutexattr_init(&a);
    pthread_mutexattr_setprotocol(&a, PTHREAD_PRIO_INHERIT);
    int rc = pthread_mutex_init(&m->mutex, &a);
    pthread_mutexattr_destroy(&a);
    return rc == 0 ? BK_OSAL_OK : BK_OSAL_ESYS;
}

void bk_osal_mutex_lock(bk_osal_mutex_t *m)
{
    pthread_mutex_lock(&m->mutex);
}
void bk_osal_mutex_unlock(bk_osal_mutex_t *m)
{
    pthread_mutex_unlock(&m->mutex);
}

int bk_osal_queue_init(bk_osal_queue_t *q, void *storage, size_t item_size, size_t capacity)
{
    if (!q || !storage || item_size == 0 || capacity == 0)
        return BK_OSAL_EARG;
    memset(q, 0, sizeof *q);
    q->storage = storage;
    q->item_size = item_size;
    q->capacity = capacity;
    if (pthread_mutex_init(&q->lock, NULL) != 0)
        return BK_OSAL_ESYS;
    return cond_init_monotonic(&q->not_empty);
}

/* Sends never block on POSIX beyond the lock: a full queue reports EFULL at once so a
 * stalled consumer can never stall the producer (the control task). */
int bk_osal_queue_send(bk_osal_queue_t *q, const void *item, uint64_t timeout_ns)
{
    (void)timeout_ns;
    pthread_mutex_lock(&q->lock);
    if (q->count == q->capacity) {
        pthread_mutex_unlock(&q->lock);
        return BK_OSAL_EFULL;
    }
    size_t tail = (q->head + q->count) % q->capacity;
    memcpy(q->storage + tail * q->item_size, item, q->item_size);
    q->count++;
    pthread_cond_signal(&q->not_empty);
    pthread_mutex_unlock(&q->lock);
    return BK_OSAL_OK;
}

int bk_osal_queue_recv(bk_osal_queue_t *q, void *item, uint64_t timeout_ns)
{
    struct timespec dl = deadline_after(timeout_ns);
    pthread_mutex_lock(&q->lock);
    while (q->count == 0) {
        if (timeout_ns == 0 || (timeout_ns != BK_OSAL_FOREVER
                                    ? pthread_cond_timedwait(&q->not_empty, &q->lock, &dl)
                                    : pthread_cond_wait(&q->not_empty, &q->lock)) == ETIMEDOUT) {
            if (q->count)
                break;
            pthread_mutex_unlock(&q->lock);
            return BK_OSAL_ETIMEOUT;
        }
    }
    memcpy(item, q->storage + q->head * q->item_size, q->item_size);
    q->head = (q->head + 1) % q->capacity;
    q->count--;
    pthread_mutex_unlock(&q->lock);
    return BK_OSAL_OK;
}

int bk_osal_event_init(bk_osal_event_t *e)
{
    if (!e)
        return BK_OSAL_EARG;
    e->pending = 0;
    if (pthread_mutex_init(&e->lock, NULL) != 0)
        return BK_OSAL_ESYS;
    return cond_init_monotonic(&e->cond);
}

void bk_osal_event_signal(bk_osal_event_t *e)
{
    pthread_mutex_lock(&e->lock);
    if (e->pending < UINT32_MAX)
        e->pending++;
    pthread_cond_signal(&e->cond);
    pthread_mutex_unlock(&e->lock);
}

void bk_osal_event_signal_from_isr(bk_osal_event_t *e)
{
    bk_osal_event_signal(e);
}

int bk_osal_event_wait(bk_osal_event_t *e, uint64_t timeout_ns)
{
    struct timespec dl = deadline_after(timeout_ns);
    pthread_mutex_lock(&e->lock);
    while (e->pending == 0) {
        int rc = timeout_ns == 0                 ? ETIMEDOUT
                 : timeout_ns == BK_OSAL_FOREVER ? pthread_cond_wait(&e->cond, &e->lock)
                                                 : pthread_cond_timedwait(&e->cond, &e->lock, &dl);
        if (rc == ETIMEDOUT && e->pending == 0) {
            pthread_mutex_unlock(&e->lock);
            return BK_OSAL_ETIMEOUT;
        }
    }
    uint32_t n = e->pending;
    e->pending = 0;
    pthread_mutex_unlock(&e->lock);
    return n > (uint32_t)INT_MAX ? INT_MAX : (int)n;
}
