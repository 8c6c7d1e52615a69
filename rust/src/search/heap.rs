//! The open list: a 4-ary min-heap of packed keys.
//!
//! An entry packs `(f, h, node)` into one `u128` — `f` and `h` are
//! non-negative floats, whose IEEE bit patterns order like the values — so a
//! comparison is a single integer compare, and the 4-ary layout halves the
//! depth of a binary heap. Ties in `f` go to the smaller `h` (deeper nodes).
//! (A bucketed variant was tried and measured slower on the street maps: the
//! open f-values of a long query crowd into a narrow band.)

/// Packs a priority: smallest `f`, then smallest `h`, then node id.
#[inline]
pub fn key(f: f64, h: f64, node: u32) -> u128 {
    debug_assert!(f >= 0.0 && h >= 0.0);
    ((f.to_bits() as u128) << 64) | (((h as f32).to_bits() as u128) << 32) | node as u128
}

/// Node id of a packed key.
#[inline]
pub fn node_of(k: u128) -> u32 {
    k as u32
}

/// `f` of a packed key.
#[inline]
pub fn f_of(k: u128) -> f64 {
    f64::from_bits((k >> 64) as u64)
}

/// A 4-ary min-heap of packed keys.
#[derive(Debug, Default, Clone)]
pub struct OpenList {
    v: Vec<u128>,
}

impl OpenList {
    /// Removes every entry (keeps the allocation).
    pub fn clear(&mut self) {
        self.v.clear();
    }
    /// Number of entries.
    pub fn len(&self) -> usize {
        self.v.len()
    }
    /// Whether the heap is empty.
    pub fn is_empty(&self) -> bool {
        self.v.is_empty()
    }
    /// Inserts a packed key.
    #[inline]
    pub fn push(&mut self, k: u128) {
        let mut i = self.v.len();
        self.v.push(k);
        while i > 0 {
            let p = (i - 1) / 4;
            if self.v[p] <= k {
                break;
            }
            self.v[i] = self.v[p];
            i = p;
        }
        self.v[i] = k;
    }
    /// Removes and returns the smallest key.
    #[inline]
    pub fn pop(&mut self) -> Option<u128> {
        let top = *self.v.first()?;
        let last = self.v.pop().unwrap();
        if !self.v.is_empty() {
            self.v[0] = last;
            self.sift_down(0);
        }
        Some(top)
    }
    /// Moves the key at `i` down to its place.
    #[inline]
    fn sift_down(&mut self, mut i: usize) {
        let n = self.v.len();
        let x = self.v[i];
        loop {
            let c = 4 * i + 1;
            if c >= n {
                break;
            }
            let mut m = c;
            for j in c + 1..(c + 4).min(n) {
                if self.v[j] < self.v[m] {
                    m = j;
                }
            }
            if self.v[m] >= x {
                break;
            }
            self.v[i] = self.v[m];
            i = m;
        }
        self.v[i] = x;
    }
}

/// Position of a node outside the indexed heap.
pub const NOT_IN_HEAP: u32 = u32::MAX;

/// A 4-ary min-heap with decrease-key: `pos[node]` tracks each node's slot
/// (the caller owns `pos` and must set it to [`NOT_IN_HEAP`] for new nodes),
/// so a node is in the heap at most once and no stale entries are popped.
#[derive(Debug, Default, Clone)]
pub struct IndexedHeap {
    v: Vec<u128>,
}

impl IndexedHeap {
    /// Removes every entry (the caller resets its positions).
    pub fn clear(&mut self) {
        self.v.clear();
    }
    /// Number of entries.
    pub fn len(&self) -> usize {
        self.v.len()
    }
    /// Whether the heap is empty.
    pub fn is_empty(&self) -> bool {
        self.v.is_empty()
    }
    #[inline]
    fn sift_up(&mut self, mut i: usize, k: u128, pos: &mut [u32]) {
        while i > 0 {
            let p = (i - 1) / 4;
            let pk = self.v[p];
            if pk <= k {
                break;
            }
            self.v[i] = pk;
            pos[node_of(pk) as usize] = i as u32;
            i = p;
        }
        self.v[i] = k;
        pos[node_of(k) as usize] = i as u32;
    }
    /// Inserts a key whose node is not in the heap, or lowers the key of a
    /// node that is (a larger key for a present node is ignored).
    #[inline]
    pub fn push_or_decrease(&mut self, k: u128, pos: &mut [u32]) {
        let n = node_of(k) as usize;
        let i = pos[n];
        if i == NOT_IN_HEAP {
            self.v.push(k);
            self.sift_up(self.v.len() - 1, k, pos);
        } else if k < self.v[i as usize] {
            self.sift_up(i as usize, k, pos);
        }
    }
    /// Removes and returns the smallest key (its node's position becomes
    /// [`NOT_IN_HEAP`]).
    #[inline]
    pub fn pop(&mut self, pos: &mut [u32]) -> Option<u128> {
        let top = *self.v.first()?;
        pos[node_of(top) as usize] = NOT_IN_HEAP;
        let last = self.v.pop().unwrap();
        let n = self.v.len();
        if n == 0 {
            return Some(top);
        }
        let mut i = 0;
        loop {
            let c = 4 * i + 1;
            if c >= n {
                break;
            }
            let mut m = c;
            for j in c + 1..(c + 4).min(n) {
                if self.v[j] < self.v[m] {
                    m = j;
                }
            }
            let mk = self.v[m];
            if mk >= last {
                break;
            }
            self.v[i] = mk;
            pos[node_of(mk) as usize] = i as u32;
            i = m;
        }
        self.v[i] = last;
        pos[node_of(last) as usize] = i as u32;
        Some(top)
    }
}

/// Resolution of [`RadixHeap`] keys: `f` is quantised to multiples of this
/// (cells), which bounds how far A* may deviate from the optimal cost.
pub const RADIX_QUANTUM: f64 = 1.0 / (1u64 << 30) as f64;

/// A monotone radix heap (Ahuja, Mehlhorn, Orlin & Tarjan 1990) over `f`
/// quantised to [`RADIX_QUANTUM`]: O(1) pushes, cheap amortised pops, for
/// searches whose popped `f` never decreases (A* with a consistent
/// heuristic). A key below the last popped one is clamped up to it, which
/// reorders by at most one quantum. Stale duplicates are the caller's to skip.
#[derive(Debug, Clone)]
pub struct RadixHeap {
    buckets: Vec<Vec<(u64, u32)>>,
    last: u64,
    len: usize,
}

impl Default for RadixHeap {
    fn default() -> Self {
        Self {
            buckets: vec![Vec::new(); 65],
            last: 0,
            len: 0,
        }
    }
}

impl RadixHeap {
    /// Removes every entry (keeps allocations).
    pub fn clear(&mut self) {
        if self.len > 0 {
            self.buckets.iter_mut().for_each(|b| b.clear());
        }
        self.last = 0;
        self.len = 0;
    }
    /// Number of entries.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether the heap is empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    #[inline]
    fn bucket(&self, k: u64) -> usize {
        (64 - (k ^ self.last).leading_zeros()) as usize
    }
    /// Inserts `node` with priority `f` (cells, ≥ 0).
    #[inline]
    pub fn push(&mut self, f: f64, node: u32) {
        let k = ((f / RADIX_QUANTUM) as u64).max(self.last);
        let b = self.bucket(k);
        self.buckets[b].push((k, node));
        self.len += 1;
    }
    /// Removes an entry of smallest key: `(f, node)`.
    #[inline]
    pub fn pop(&mut self) -> Option<(f64, u32)> {
        if self.len == 0 {
            return None;
        }
        if self.buckets[0].is_empty() {
            let i = (1..65).find(|&i| !self.buckets[i].is_empty()).unwrap();
            let moved = std::mem::take(&mut self.buckets[i]);
            self.last = moved.iter().map(|e| e.0).min().unwrap();
            for &e in &moved {
                let b = self.bucket(e.0);
                self.buckets[b].push(e);
            }
            // give the allocation back to the (now empty) bucket
            let mut moved = moved;
            moved.clear();
            self.buckets[i] = moved;
        }
        self.len -= 1;
        self.buckets[0]
            .pop()
            .map(|(k, n)| (k as f64 * RADIX_QUANTUM, n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pops_in_order() {
        let mut h = OpenList::default();
        let mut s = 12345u64;
        let mut vals = Vec::new();
        for i in 0..2000u32 {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            let f = (s >> 40) as f64 / 1000.0;
            vals.push((f, i));
            h.push(key(f, 0.0, i));
        }
        vals.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (f, i) in vals {
            let k = h.pop().unwrap();
            assert_eq!(node_of(k), i);
            assert_eq!(f_of(k), f);
        }
        assert!(h.pop().is_none());
    }

    #[test]
    fn indexed_heap_decrease_key() {
        let mut h = IndexedHeap::default();
        let mut pos = vec![NOT_IN_HEAP; 1000];
        let mut best = vec![f64::INFINITY; 1000];
        let mut s = 99u64;
        for _ in 0..5000 {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            let n = (s >> 33) as usize % 1000;
            let f = (s >> 45) as f64 / 7.0;
            best[n] = best[n].min(f);
            h.push_or_decrease(key(f, 0.0, n as u32), &mut pos);
        }
        let mut expect: Vec<(f64, u32)> = best
            .iter()
            .enumerate()
            .filter(|(_, f)| f.is_finite())
            .map(|(i, &f)| (f, i as u32))
            .collect();
        expect.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        assert_eq!(h.len(), expect.len());
        for (f, n) in expect {
            let k = h.pop(&mut pos).unwrap();
            assert_eq!((f_of(k), node_of(k)), (f, n));
            assert_eq!(pos[n as usize], NOT_IN_HEAP);
        }
    }

    #[test]
    fn radix_heap_monotone_order() {
        let mut h = RadixHeap::default();
        let mut s = 5u64;
        let mut cur = 0.0;
        let mut pending: Vec<f64> = Vec::new();
        for step in 0..20000 {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            if step % 3 != 2 || pending.is_empty() {
                let f = cur + ((s >> 40) as f64) / 1e5;
                pending.push(f);
                h.push(f, step as u32);
            } else {
                pending.sort_by(|a, b| b.total_cmp(a));
                let want = pending.pop().unwrap();
                let (f, _) = h.pop().unwrap();
                assert!((f - want).abs() <= 2.0 * RADIX_QUANTUM, "{f} vs {want}");
                cur = f;
            }
        }
    }

    #[test]
    fn ties_prefer_small_h() {
        let mut h = OpenList::default();
        h.push(key(5.0, 3.0, 1));
        h.push(key(5.0, 1.0, 2));
        h.push(key(4.0, 4.0, 3));
        assert_eq!(node_of(h.pop().unwrap()), 3);
        assert_eq!(node_of(h.pop().unwrap()), 2);
    }
}
