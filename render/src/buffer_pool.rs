//! Large per-frame buffers kept for the next frame instead of freed.
//!
//! A frame's largest buffers (the PAL panorama's G-buffer is 113 MB at full
//! resolution) are made and dropped once per camera per frame, two frames at
//! a time. Handed back to the allocator, they left holes that the next
//! frames' buffers filled differently each time, so its arenas grew in steps
//! over the first ~74 frames of a long run (831 -> 888 MB resident). Kept
//! and reused, the same few blocks serve every frame: with the G-buffers'
//! samples pooled (`gbuffer::SAMPLE_POOL`) and a frame holding one G-buffer
//! at a time, 400 frames stay at 800-811 MB from the second frame on.

use std::sync::Mutex;

/// How many buffers a pool keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Keep {
    /// At most this many.
    Buffers(usize),
    /// One per thread of rayon's pool: the pipeline has as many frames in
    /// flight as threads, each holding one buffer at a time.
    PerThread,
}

/// Free buffers of one element type, best fit first.
#[derive(Debug)]
pub struct BufferPool<T> {
    free: Mutex<Vec<Vec<T>>>,
    /// Most buffers kept; the smallest go first when more are given back.
    keep: Keep,
    /// Buffers of fewer elements than this are left to the allocator.
    min_len: usize,
}

impl<T> BufferPool<T> {
    /// A pool keeping up to `keep` buffers of at least `min_len` elements.
    pub const fn new(keep: Keep, min_len: usize) -> BufferPool<T> {
        BufferPool {
            free: Mutex::new(Vec::new()),
            keep,
            min_len,
        }
    }

    /// The most buffers kept now.
    fn limit(&self) -> usize {
        match self.keep {
            Keep::Buffers(n) => n,
            Keep::PerThread => rayon::current_num_threads(),
        }
    }

    /// An empty buffer with room for `len` elements: the smallest kept one
    /// that is large enough, else a new one.
    pub fn take(&self, len: usize) -> Vec<T> {
        if len >= self.min_len {
            let mut free = self.lock();
            let best = (0..free.len())
                .filter(|&i| free[i].capacity() >= len)
                .min_by_key(|&i| free[i].capacity());
            if let Some(i) = best {
                return free.swap_remove(i);
            }
        }
        Vec::with_capacity(len)
    }

    /// Keeps `buf` (emptied) for a later [`BufferPool::take`].
    pub fn give(&self, mut buf: Vec<T>) {
        if buf.capacity() < self.min_len.max(1) {
            return;
        }
        buf.clear();
        let limit = self.limit();
        let mut free = self.lock();
        free.push(buf);
        // the smallest buffer goes back to the allocator (freed unlocked)
        let smallest = (0..free.len()).min_by_key(|&i| free[i].capacity());
        let evicted = match smallest {
            Some(i) if free.len() > limit => Some(free.swap_remove(i)),
            _ => None,
        };
        drop(free);
        drop(evicted);
    }

    /// Buffers kept now.
    pub fn kept(&self) -> usize {
        self.lock().len()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<Vec<T>>> {
        // a panic while holding the lock leaves a valid list of buffers
        self.free.lock().unwrap_or_else(|e| e.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn takes_the_smallest_buffer_large_enough_and_reuses_its_memory() {
        let pool = BufferPool::<u32>::new(Keep::Buffers(4), 10);
        let (a, b) = (
            Vec::<u32>::with_capacity(100),
            Vec::<u32>::with_capacity(50),
        );
        let (pa, pb) = (a.as_ptr(), b.as_ptr());
        pool.give(a);
        pool.give(b);
        assert_eq!(pool.kept(), 2);
        // 40 fits both: the 50 is taken, the 100 stays
        let got = pool.take(40);
        assert_eq!((got.as_ptr(), got.len()), (pb, 0));
        // 80 fits only the 100
        let large = pool.take(80);
        assert_eq!(large.as_ptr(), pa);
        assert_eq!(pool.kept(), 0);
        // nothing kept: a new buffer with room
        assert!(pool.take(200).capacity() >= 200);
    }

    #[test]
    fn keeps_at_most_its_limit_dropping_the_smallest_and_skips_small_buffers() {
        let pool = BufferPool::<u8>::new(Keep::Buffers(2), 10);
        pool.give(Vec::with_capacity(5));
        assert_eq!(pool.kept(), 0);
        for cap in [30, 10, 20] {
            pool.give(vec![7; cap]);
        }
        assert_eq!(pool.kept(), 2);
        let (x, y) = (pool.take(10), pool.take(10));
        // the 10 was dropped; the 20 and the 30 remain, emptied
        assert_eq!((x.capacity(), y.capacity()), (20, 30));
        assert!(x.is_empty() && y.is_empty());
        // requests below the minimum never take a kept buffer
        pool.give(x);
        assert!(pool.take(3).capacity() < 20);
        assert_eq!(pool.kept(), 1);
    }

    #[test]
    fn keeps_one_buffer_per_thread_of_the_pool_it_runs_in() {
        let pool = BufferPool::<u8>::new(Keep::PerThread, 1);
        for threads in [1, 3] {
            let p = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            p.install(|| {
                for cap in 1..=5 {
                    pool.give(Vec::with_capacity(cap * 8));
                }
            });
            assert_eq!(pool.kept(), threads, "{threads} threads");
            // the largest were kept
            let p3 = pool.take(1);
            assert_eq!(p3.capacity() / 8, 6 - threads);
            while pool.kept() > 0 {
                pool.take(1);
            }
        }
    }
}
