//! Independent jobs of unequal cost on a fixed number of threads, longest
//! first: the ensembles' and the studies' scheduler.
//!
//! Each thread takes the next job from one queue sorted by decreasing cost,
//! so the last jobs to start are the shortest and no thread idles long at
//! the end (greedy longest-processing-time scheduling). A parallel iterator
//! would split the list in halves instead, leaving one thread the long jobs
//! to the end.

use std::collections::VecDeque;
use std::sync::{Mutex, MutexGuard};

/// Runs `f` on every item on `jobs` threads of `pool`, starting them in
/// decreasing `cost` (equal costs in the given order), and returns the
/// results in the given order, so that they do not depend on the schedule.
pub(crate) fn longest_first<T, R>(
    pool: &rayon::ThreadPool,
    jobs: usize,
    items: Vec<T>,
    cost: impl Fn(&T) -> u64,
    f: impl Fn(T) -> R + Sync,
) -> Vec<R>
where
    T: Send,
    R: Send,
{
    let n = items.len();
    let mut order: Vec<(usize, T)> = items.into_iter().enumerate().collect();
    order.sort_by_key(|(_, t)| std::cmp::Reverse(cost(t)));
    let queue = Mutex::new(VecDeque::from(order));
    let done = Mutex::new(Vec::with_capacity(n));
    pool.scope(|s| {
        for _ in 0..jobs.max(1) {
            s.spawn(|_| loop {
                let next = lock(&queue).pop_front();
                let Some((i, item)) = next else { break };
                let r = f(item);
                lock(&done).push((i, r));
            });
        }
    });
    let mut done = done.into_inner().unwrap_or_else(|e| e.into_inner());
    done.sort_by_key(|(i, _)| *i);
    done.into_iter().map(|(_, r)| r).collect()
}

/// A lock of the queue or the results: a job that panicked did so outside
/// it, so what it guards is whole even if poisoned.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pool(n: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    }

    #[test]
    fn one_thread_starts_the_jobs_longest_first_and_ties_in_order() {
        let started = Mutex::new(Vec::new());
        let items = vec![(3, 'a'), (9, 'b'), (1, 'c'), (9, 'd'), (5, 'e')];
        let out = longest_first(
            &pool(1),
            1,
            items,
            |t| t.0,
            |t| {
                started.lock().unwrap().push(t.1);
                t.1.to_ascii_uppercase()
            },
        );
        assert_eq!(started.into_inner().unwrap(), ['b', 'd', 'e', 'a', 'c']);
        assert_eq!(out, ['A', 'B', 'C', 'D', 'E']);
    }

    #[test]
    fn every_job_runs_once_and_results_keep_the_given_order_on_any_thread_count() {
        for threads in [1, 2, 3, 8] {
            let items: Vec<u64> = (0..40).map(|k| (k * 7919) % 13).collect();
            let calls = std::sync::atomic::AtomicUsize::new(0);
            let out = longest_first(
                &pool(threads),
                threads,
                items.clone(),
                |&c| c,
                |c| {
                    calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    c * 10
                },
            );
            assert_eq!(calls.into_inner(), items.len(), "{threads} threads");
            let want: Vec<u64> = items.iter().map(|c| c * 10).collect();
            assert_eq!(out, want, "{threads} threads");
        }
        let none: Vec<u64> = longest_first(&pool(2), 2, Vec::<u64>::new(), |&c| c, |c| c);
        assert!(none.is_empty());
    }

    #[test]
    fn the_last_job_to_start_is_the_shortest_on_two_threads() {
        // The queue hands jobs out in sorted order whatever the threads do,
        // so the job taken last is the cheapest one.
        let started = Mutex::new(Vec::new());
        let items: Vec<u64> = vec![2, 50, 1, 40, 30, 3];
        longest_first(
            &pool(2),
            2,
            items,
            |&c| c,
            |c| {
                started.lock().unwrap().push(c);
            },
        );
        let started = started.into_inner().unwrap();
        assert_eq!(started.len(), 6);
        let mut top2 = started[..2].to_vec();
        top2.sort_unstable();
        assert_eq!(top2, [40, 50], "the two longest start first: {started:?}");
    }
}
