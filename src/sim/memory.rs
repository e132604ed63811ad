//! Large arrays of the event loop on transparent huge pages (issue 12, large N).
//!
//! At N = 2·10⁵ the cell slots (16 MB at η = 0.2) and the particle records (13 MB) are read
//! at random places by every event; on 4 KiB pages nearly every such read also misses the TLB
//! (a few thousand entries cover only a few MB). Where the kernel leaves huge pages to the
//! program (`/sys/kernel/mm/transparent_hugepage/enabled` = `madvise`, a common default),
//! [`filled`] asks for them before the memory is first touched. Nothing else changes: the same
//! values, the same layout, the same results; on other systems it is a plain `vec!`.

/// Arrays smaller than this stay on ordinary pages (a huge page is 2 MiB).
const MIN_BYTES: usize = 4 << 20;

/// `vec![value; len]`, on transparent huge pages where the system allows it.
pub fn filled<T: Clone>(len: usize, value: T) -> Vec<T> {
    let bytes = len.saturating_mul(std::mem::size_of::<T>());
    if bytes < MIN_BYTES {
        return vec![value; len];
    }
    let mut v: Vec<T> = Vec::with_capacity(len);
    advise_huge(v.as_mut_ptr() as *mut u8, bytes);
    v.resize(len, value);
    v
}

#[cfg(target_os = "linux")]
fn advise_huge(ptr: *mut u8, bytes: usize) {
    const HUGE: usize = 2 << 20;
    let start = (ptr as usize).next_multiple_of(HUGE);
    let end = (ptr as usize + bytes) / HUGE * HUGE;
    if end > start {
        // SAFETY: [start, end) lies inside the allocation just made for `bytes` bytes; the
        // advice only changes how the kernel backs those pages, never their contents.
        unsafe {
            libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge(_ptr: *mut u8, _bytes: usize) {}

#[cfg(test)]
mod tests {
    #[test]
    fn filled_equals_vec() {
        for len in [0, 3, (5 << 20) / 8 + 7] {
            assert_eq!(super::filled(len, 1.5f64), vec![1.5f64; len]);
        }
    }
}
