//! Work shared by two threads: the whole-shot solve is a few dozen pieces of a fraction of a
//! millisecond each, some waiting on others (a bone on its parent's depth), so they are handed
//! out as they become ready rather than split in two fixed halves, which leaves a thread idle
//! when one half holds the longer chain. Every piece's result depends on its inputs only, never
//! on which thread ran it or when: the answer is the same on one thread or two. The second
//! thread is kept between solves ([`join`]): a solve shares out its work five or six times, and
//! starting a thread each time cost some 0.4 ms of a solve's 8.

use std::sync::{Condvar, Mutex, MutexGuard, OnceLock, PoisonError};

/// What the workers share.
struct Queue {
    /// Tasks whose dependencies are done, not started.
    ready: Vec<usize>,
    /// Per task, how many of its dependencies are not done.
    waiting: Vec<usize>,
    /// Tasks not done.
    left: usize,
    /// A task panicked: the other worker stops (the panic is passed on).
    failed: bool,
}

/// Runs `task(t)` for every task `t` once all of `deps[t]` (indices of tasks) are done, on two
/// threads when `parallel` (the calling one and one more). Of the ready tasks the one heading the
/// longest chain of tasks waiting on it goes first (the lowest index on a tie), so the chain that
/// decides the end starts early. Panics if the dependencies have a cycle (before running any).
pub(crate) fn run_graph(deps: &[Vec<usize>], parallel: bool, task: impl Fn(usize) + Sync) {
    let n = deps.len();
    let mut dependents = vec![Vec::new(); n];
    for (t, ds) in deps.iter().enumerate() {
        for &d in ds {
            dependents[d].push(t);
        }
    }
    let chain = chain_lengths(&dependents);
    let waiting: Vec<usize> = deps.iter().map(Vec::len).collect();
    let queue = Mutex::new(Queue {
        ready: (0..n).filter(|&t| waiting[t] == 0).collect(),
        waiting,
        left: n,
        failed: false,
    });
    let wake = Condvar::new();
    let worker = || {
        let mut q = lock(&queue);
        loop {
            let pick = (0..q.ready.len())
                .max_by_key(|&k| (chain[q.ready[k]], std::cmp::Reverse(q.ready[k])));
            let t = match pick {
                _ if q.failed || q.left == 0 => return,
                Some(k) => q.ready.swap_remove(k),
                None => {
                    q = wake.wait(q).unwrap_or_else(PoisonError::into_inner);
                    continue;
                }
            };
            drop(q);
            let guard = FailOnPanic(&queue, &wake);
            task(t);
            std::mem::drop(guard);
            q = lock(&queue);
            q.left -= 1;
            for &d in &dependents[t] {
                q.waiting[d] -= 1;
                if q.waiting[d] == 0 {
                    q.ready.push(d);
                }
            }
            wake.notify_all();
        }
    };
    if parallel && n > 1 {
        join(worker, worker);
    } else {
        worker();
    }
}

/// `a()` on another thread beside `b()` on this one, both finished before it returns (a panic in
/// either is passed on once both are). The other thread is this thread's helper, started the
/// first time and kept waiting between calls (starting a thread costs several times a wake-up);
/// a call made while the helper is busy (from `b`) starts a scoped thread instead.
pub(crate) fn join<A, B, RA, RB>(a: A, b: B) -> (RA, RB)
where
    A: FnOnce() -> RA + Send,
    RA: Send,
    B: FnOnce() -> RB,
{
    let helper = HELPER.try_with(|h| h.take()).ok().flatten();
    let Some(helper) = helper else {
        return std::thread::scope(|sc| {
            let other = sc.spawn(a);
            let rb = b();
            match other.join() {
                Ok(ra) => (ra, rb),
                Err(e) => std::panic::resume_unwind(e),
            }
        });
    };
    // Put back (for the next call) however this one ends.
    struct Return(Option<Helper>);
    impl Drop for Return {
        fn drop(&mut self) {
            let h = self.0.take();
            let _ = HELPER.try_with(|slot| slot.set(h));
        }
    }
    let back = Return(Some(helper));
    let helper = back.0.as_ref().expect("just put there");
    let mut ra = None;
    let job = || ra = Some(a());
    let job: Box<dyn FnOnce() + Send + '_> = Box::new(job);
    // SAFETY: the job borrows from this frame; `Pending` waits in its drop, on every path out of
    // this function (a panic in `b` included), until the helper has run it and let it go, so
    // nothing it borrows is used after this frame ends.
    let job: Job = unsafe { std::mem::transmute::<Box<dyn FnOnce() + Send + '_>, Job>(job) };
    let pending = helper.send(job);
    let rb = b();
    let outcome = pending.wait();
    if let Err(e) = outcome {
        std::panic::resume_unwind(e);
    }
    (ra.expect("the helper ran the job"), rb)
}

/// A job for a helper thread, its borrows' lifetime erased (see [`join`]).
type Job = Box<dyn FnOnce() + Send + 'static>;

/// What a job left: nothing, or its panic.
type Outcome = Result<(), Box<dyn std::any::Any + Send>>;

enum Slot {
    Idle,
    Job(Job),
    Done(Outcome),
    Quit,
}

/// A thread kept for one calling thread's [`join`]s.
struct Helper {
    shared: std::sync::Arc<(Mutex<Slot>, Condvar)>,
}

std::thread_local! {
    /// This thread's helper, started on first use: `None` while a `join` holds it.
    static HELPER: std::cell::Cell<Option<Helper>> = std::cell::Cell::new(Some(Helper::start()));
}

impl Helper {
    fn start() -> Helper {
        let shared = std::sync::Arc::new((Mutex::new(Slot::Idle), Condvar::new()));
        let theirs = shared.clone();
        std::thread::Builder::new()
            .name("celcap-helper".into())
            .spawn(move || {
                let (slot, wake) = &*theirs;
                let mut s = slot.lock().unwrap_or_else(PoisonError::into_inner);
                loop {
                    match std::mem::replace(&mut *s, Slot::Idle) {
                        Slot::Job(job) => {
                            drop(s);
                            let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(job));
                            s = slot.lock().unwrap_or_else(PoisonError::into_inner);
                            *s = Slot::Done(out);
                            wake.notify_all();
                        }
                        Slot::Quit => return,
                        other => {
                            *s = other;
                            s = wake.wait(s).unwrap_or_else(PoisonError::into_inner);
                        }
                    }
                }
            })
            .expect("a helper thread starts");
        Helper { shared }
    }

    fn send(&self, job: Job) -> Pending<'_> {
        let (slot, wake) = &*self.shared;
        *slot.lock().unwrap_or_else(PoisonError::into_inner) = Slot::Job(job);
        wake.notify_all();
        Pending(self, None)
    }
}

impl Drop for Helper {
    fn drop(&mut self) {
        let (slot, wake) = &*self.shared;
        *slot.lock().unwrap_or_else(PoisonError::into_inner) = Slot::Quit;
        wake.notify_all();
    }
}

/// A job handed to a helper: waited for when dropped (its outcome, once it has one).
struct Pending<'a>(&'a Helper, Option<Outcome>);

impl Pending<'_> {
    fn wait(mut self) -> Outcome {
        self.finish();
        let out = self.1.take().expect("finished");
        // Nothing left to wait for.
        std::mem::forget(self);
        out
    }

    fn finish(&mut self) {
        if self.1.is_some() {
            return;
        }
        let (slot, wake) = &*self.0.shared;
        let mut s = slot.lock().unwrap_or_else(PoisonError::into_inner);
        loop {
            match std::mem::replace(&mut *s, Slot::Idle) {
                Slot::Done(out) => {
                    self.1 = Some(out);
                    return;
                }
                other => {
                    *s = other;
                    s = wake.wait(s).unwrap_or_else(PoisonError::into_inner);
                }
            }
        }
    }
}

impl Drop for Pending<'_> {
    fn drop(&mut self) {
        self.finish();
    }
}

/// `f(i)` for i in `0..n`, in order; on two threads when `parallel`, in chunks handed out as
/// the threads come for them (a thread slow to start, on a busy machine, takes fewer).
pub(crate) fn map_chunks<T: Send + Sync>(
    n: usize,
    parallel: bool,
    f: impl Fn(usize) -> T + Sync,
) -> Vec<T> {
    let chunk = |r: std::ops::Range<usize>| r.map(&f).collect();
    map_chunks_beside(n, parallel && n > CHUNK, chunk, || ()).0
}

/// How many items [`map_chunks`] and [`map_chunks_beside`] hand a thread at a time.
const CHUNK: usize = 64;

/// The items of `0..n` made by `f` in chunks (a range of them at a time, its items in order),
/// with one more task, `other`, run beside them: on two threads when `parallel`, `other` first,
/// the chunks on the other thread until it is done.
pub(crate) fn map_chunks_beside<T: Send + Sync, U: Send + Sync>(
    n: usize,
    parallel: bool,
    f: impl Fn(std::ops::Range<usize>) -> Vec<T> + Sync,
    other: impl FnOnce() -> U + Send,
) -> (Vec<T>, U) {
    if !parallel {
        return (f(0..n), other());
    }
    let chunks = n.div_ceil(CHUNK);
    let out: Vec<OnceLock<Vec<T>>> = (0..chunks).map(|_| OnceLock::new()).collect();
    let other = Beside::new(other);
    run_graph(&vec![Vec::new(); chunks + 1], true, |t| {
        if t == 0 {
            other.run();
        } else {
            let c = t - 1;
            let _ = out[c].set(f(c * CHUNK..n.min((c + 1) * CHUNK)));
        }
    });
    let done = other.into_inner();
    let out = out
        .into_iter()
        .flat_map(|c| c.into_inner().unwrap_or_default())
        .collect();
    (out, done)
}

/// A task run once as a piece of a graph of pieces run by [`run_graph`] (whose task is `Fn`),
/// and what it gave.
pub(crate) struct Beside<F, U> {
    task: Mutex<Option<F>>,
    out: OnceLock<U>,
}

impl<F: FnOnce() -> U, U> Beside<F, U> {
    pub(crate) fn new(task: F) -> Self {
        Beside {
            task: Mutex::new(Some(task)),
            out: OnceLock::new(),
        }
    }

    /// Runs the task, the first time.
    pub(crate) fn run(&self) {
        let task = self
            .task
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take();
        if let Some(task) = task {
            let _ = self.out.set(task());
        }
    }

    /// What the task gave. Panics if it has not run.
    pub(crate) fn into_inner(self) -> U {
        self.out.into_inner().expect("every piece runs")
    }
}

/// The queue, whether or not a panicking worker held it (a panic never leaves it half updated:
/// tasks run outside the lock).
fn lock(queue: &Mutex<Queue>) -> MutexGuard<'_, Queue> {
    queue.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Per task, the number of tasks in the longest chain starting at it (itself included).
/// Panics if the dependencies have a cycle.
fn chain_lengths(dependents: &[Vec<usize>]) -> Vec<usize> {
    let n = dependents.len();
    // A topological order (every task after those it waits on), then back to front.
    let mut waiting = vec![0usize; n];
    for ds in dependents {
        for &d in ds {
            waiting[d] += 1;
        }
    }
    let mut order: Vec<usize> = (0..n).filter(|&t| waiting[t] == 0).collect();
    let mut k = 0;
    while k < order.len() {
        for &d in &dependents[order[k]] {
            waiting[d] -= 1;
            if waiting[d] == 0 {
                order.push(d);
            }
        }
        k += 1;
    }
    assert_eq!(order.len(), n, "run_graph: the dependencies have a cycle");
    let mut len = vec![0usize; n];
    for &t in order.iter().rev() {
        len[t] = 1 + dependents[t].iter().map(|&d| len[d]).max().unwrap_or(0);
    }
    len
}

/// Marks the queue failed when dropped during a panic (the other worker must not wait forever
/// for a task that will never be done).
struct FailOnPanic<'a>(&'a Mutex<Queue>, &'a Condvar);

impl Drop for FailOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            let mut q = lock(self.0);
            q.failed = true;
            self.1.notify_all();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn every_task_runs_once_after_its_dependencies() {
        // A tree like a skeleton's: task t waits on (t - 1) / 2.
        let n = 40;
        let deps: Vec<Vec<usize>> = (0..n)
            .map(|t| if t == 0 { vec![] } else { vec![(t - 1) / 2] })
            .collect();
        for parallel in [false, true] {
            let clock = AtomicUsize::new(0);
            let at: Vec<AtomicUsize> = (0..n).map(|_| AtomicUsize::new(usize::MAX)).collect();
            run_graph(&deps, parallel, |t| {
                for &d in &deps[t] {
                    assert!(at[d].load(Ordering::SeqCst) != usize::MAX);
                }
                let was = at[t].swap(clock.fetch_add(1, Ordering::SeqCst), Ordering::SeqCst);
                assert_eq!(was, usize::MAX, "task {t} ran twice");
            });
            assert!(at.iter().all(|a| a.load(Ordering::SeqCst) < n));
        }
    }

    #[test]
    fn chunks_come_back_in_order_with_the_task_beside_them() {
        for n in [0, 1, 63, 64, 65, 1000] {
            let want: Vec<usize> = (0..n).map(|i| i * i).collect();
            for parallel in [false, true] {
                assert_eq!(map_chunks(n, parallel, |i| i * i), want);
                let (got, other) =
                    map_chunks_beside(n, parallel, |r| r.map(|i| i * i).collect(), || n + 1);
                assert_eq!((got, other), (want.clone(), n + 1));
            }
        }
    }

    #[test]
    fn join_runs_both_and_gives_back_both_answers() {
        let text = String::from("borrowed");
        for k in 0..50usize {
            let (a, b) = join(|| text.len() + k, || k * 2);
            assert_eq!((a, b), (8 + k, 2 * k));
        }
        // The helper's thread is not this one.
        let (theirs, ours) = join(
            || std::thread::current().id(),
            || std::thread::current().id(),
        );
        assert_ne!(theirs, ours);
    }

    #[test]
    fn joins_nest_and_run_from_many_threads_at_once() {
        let sum = |n: usize| (0..n).sum::<usize>();
        std::thread::scope(|sc| {
            for t in 0..4 {
                sc.spawn(move || {
                    for k in 0..20 {
                        // Nested in both halves: the first on the helper's own helper, the second
                        // (the helper busy) on a scoped thread.
                        let ((a, b), (c, d)) =
                            join(|| join(|| sum(k), || sum(t)), || join(|| sum(t + k), || k));
                        assert_eq!((a, b, c, d), (sum(k), sum(t), sum(t + k), k));
                    }
                });
            }
        });
    }

    #[test]
    fn a_panic_on_either_side_is_passed_on_and_the_helper_still_works() {
        for side in 0..2 {
            let r = std::panic::catch_unwind(|| {
                join(
                    || assert!(side != 0, "the helper's side"),
                    || assert!(side != 1, "this side"),
                )
            });
            let e = r.expect_err("a panic");
            let msg = (e.downcast_ref::<&str>().copied())
                .or(e.downcast_ref::<String>().map(String::as_str))
                .unwrap_or_default();
            let want = ["the helper's side", "this side"][side];
            assert!(msg.contains(want), "{msg}");
            assert_eq!(join(|| 1, || 2), (1, 2));
        }
        // A panic on this side waits for the helper's job, which borrows from this frame.
        let done = std::sync::atomic::AtomicBool::new(false);
        let r = std::panic::catch_unwind(|| {
            join(
                || {
                    std::thread::sleep(std::time::Duration::from_millis(50));
                    done.store(true, Ordering::SeqCst);
                },
                || panic!("early"),
            )
        });
        assert!(r.is_err());
        assert!(
            done.load(Ordering::SeqCst),
            "returned before the helper's job was done"
        );
    }

    #[test]
    fn chains_are_counted_from_their_head() {
        // 0 -> 1 -> 2, 0 -> 3.
        let dependents = vec![vec![1, 3], vec![2], vec![], vec![]];
        assert_eq!(chain_lengths(&dependents), vec![3, 2, 1, 1]);
    }

    #[test]
    fn a_panicking_task_is_passed_on() {
        let deps: Vec<Vec<usize>> = (0..8)
            .map(|t| if t == 0 { vec![] } else { vec![0] })
            .collect();
        let r = std::panic::catch_unwind(|| {
            run_graph(&deps, true, |t| assert!(t != 3, "task 3"));
        });
        assert!(r.is_err());
    }
}
