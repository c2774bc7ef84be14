//! Compressed sparse rows by counting sort: the one builder behind every CSR table that groups
//! values by a key (backward tap tables, pooling members, reverse graph edges, boundary
//! half-edges per vertex).
//!
//! Linear in the number of pairs, and stable: within a row the values keep the order in which
//! the pairs came, so the result is deterministic whatever the thread count of the caller.

/// Group `pairs` of (row, value) into `rows` rows: returns `offsets` (`rows + 1`, row r's values
/// are `values[offsets[r]..offsets[r + 1]]`) and `values`, each row in the pairs' order.
///
/// The iterator is walked twice (once to count, once to fill), so it must yield the same pairs
/// both times. Every row must be below `rows`, and the pair count must fit in a `u32`.
pub fn by_row<I>(rows: usize, pairs: I) -> (Vec<u32>, Vec<u32>)
where
    I: Iterator<Item = (u32, u32)> + Clone,
{
    let mut offsets = vec![0u32; rows + 1];
    for (r, _) in pairs.clone() {
        offsets[r as usize + 1] += 1;
    }
    for r in 0..rows {
        offsets[r + 1] += offsets[r];
    }
    let mut fill = offsets[..rows].to_vec();
    let mut values = vec![0u32; offsets[rows] as usize];
    for (r, v) in pairs {
        let f = &mut fill[r as usize];
        values[*f as usize] = v;
        *f += 1;
    }
    (offsets, values)
}

#[cfg(test)]
mod tests {
    use super::by_row;

    #[test]
    fn groups_stably_and_keeps_empty_rows() {
        let pairs = [(2u32, 10u32), (0, 11), (2, 12), (0, 13), (3, 14)];
        let (offsets, values) = by_row(5, pairs.iter().copied());
        assert_eq!(offsets, vec![0, 2, 2, 4, 5, 5]);
        assert_eq!(values, vec![11, 13, 10, 12, 14]);
        let (offsets, values) = by_row(2, std::iter::empty());
        assert_eq!((offsets, values), (vec![0, 0, 0], vec![]));
    }
}
