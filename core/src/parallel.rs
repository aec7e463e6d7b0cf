//! Work spread over the machine's cores with scoped threads: the simulator's survey points, a batch of
//! recordings, a batch of queries. Results come back in the items' order, so what a seed makes does not
//! depend on how many cores there are.

/// `f(index, item)` for every item of `items`, in chunks over at most 16 threads, in order. A panic in `f`
/// is carried to the caller.
pub fn map<T: Sync, R: Send>(items: &[T], f: impl Fn(usize, &T) -> R + Sync) -> Vec<R> {
    let threads = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get).clamp(1, 16);
    let chunk = items.len().div_ceil(threads).max(1);
    let f = &f;
    std::thread::scope(|scope| {
        let handles: Vec<_> = items
            .chunks(chunk)
            .enumerate()
            .map(|(c, part)| {
                scope.spawn(move || part.iter().enumerate().map(|(i, t)| f(c * chunk + i, t)).collect::<Vec<R>>())
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect()
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn results_keep_the_items_order_and_indices() {
        let items: Vec<u32> = (0..1001).collect();
        let out = super::map(&items, |i, &x| (i, x * 2));
        assert_eq!(out.len(), 1001);
        assert!(out.iter().enumerate().all(|(k, &(i, y))| i == k && y == 2 * k as u32));
        assert!(super::map(&[] as &[u8], |_, _| 0).is_empty());
    }
}
