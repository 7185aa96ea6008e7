/*
 * srv_pool.c - bounded worker pool: HTTP threads submit, workers run, a full queue refuses.
 * Thread-safety: the queue's mutex guards the queue.
 */
#include <stdlib.h>

#include "srv.h"

static void *worker(void *arg)
{
    srv_pool *p = arg;
    for (;;) {
        pthread_mutex_lock(&p->lock);
        while (!p->head && !p->stopping)
            pthread_cond_wait(&p->work, &p->lock);
        srv_task *t = p->head;
        if (!t) { /* stopping with nothing left */
            pthread_mutex_unlock(&p->lock);
            return NULL;
        }
        p->head = t->next;
        if (!p->head)
            p->tail = NULL;
        p->n_tasks--;
        pthread_mutex_unlock(&p->lock);
        t->run(t->arg);
        free(t);
    }
}

int srv_pool_start(srv_pool *p, size_t n_threads, size_t max_tasks)
{
    pthread_mutex_init(&p->lock, NULL);
    pthread_cond_init(&p->work, NULL);
    p->head = p->tail = NULL;
    p->n_tasks = 0;
    p->max_tasks = max_tasks;
    p->stopping = false;
    p->threads = calloc(n_threads, sizeof *p->threads);
    p->n_threads = 0;
    if (!p->threads)
        return -1;
    for (size_t i = 0; i < n_threads; i++)
        if (pthread_create(&p->threads[p->n_threads], NULL, worker, p) == 0)
            p->n_threads++;
    return p->n_threads ? 0 : -1;
}

bool srv_pool_submit(srv_pool *p, void (*run)(void *), void *arg)
{
    srv_task *t = malloc(sizeof *t);
    if (!t)
        return false;
    *t = (srv_task){run, arg, NULL};
    pthread_mutex_lock(&p->lock);
    if (p->n_tasks >= p->max_tasks || p->stopping) {
        pthread_mutex_unlock(&p->lock);
        free(t);
        return false;
    }
    if (p->tail)
        p->tail->next = t;
    else
        p->head = t;
    p->tail = t;
    p->n_tasks++;
    pthread_cond_signal(&p->work);
    pthread_mutex_unlock(&p->lock);
    return true;
}

size_t srv_pool_depth(srv_pool *p)
{
    pthread_mutex_lock(&p->lock);
    const size_t n = p->n_tasks;
    pthread_mutex_unlock(&p->lock);
    return n;
}

void srv_pool_stop(srv_pool *p)
{
    pthread_mutex_lock(&p->lock);
    p->stopping = true;
    pthread_cond_broadcast(&p->work);
    pthread_mutex_unlock(&p->lock);
    for (size_t i = 0; i < p->n_threads; i++)
        pthread_join(p->threads[i], NULL);
    free(p->threads);
    p->threads = NULL;
    pthread_mutex_destroy(&p->lock);
    pthread_cond_destroy(&p->work);
}
