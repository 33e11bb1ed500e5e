//! Elementwise broadcasting (the windowed ops' output size is the kernels'
//! [`nanou_kernels::shape::output_size`]).

/// NumPy-style broadcast of two shapes (right-aligned; each pair of dimensions equal or one of
/// them 1), as TFLite's ADD does. `None` if they do not broadcast.
pub(super) fn broadcast(a: &[usize], b: &[usize]) -> Option<Vec<usize>> {
    let rank = a.len().max(b.len());
    let dim = |s: &[usize], i: usize| {
        // Dimension i of the right-aligned shape; missing leading dimensions are 1.
        let offset = rank - s.len();
        if i < offset { 1 } else { s[i - offset] }
    };
    (0..rank)
        .map(|i| match (dim(a, i), dim(b, i)) {
            (x, y) if x == y => Some(x),
            (1, y) => Some(y),
            (x, 1) => Some(x),
            _ => None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn broadcast_follows_numpy() {
        assert_eq!(broadcast(&[1, 4, 4, 3], &[3]), Some(vec![1, 4, 4, 3]));
        assert_eq!(
            broadcast(&[1, 4, 1, 3], &[2, 1, 5, 1]),
            Some(vec![2, 4, 5, 3])
        );
        assert_eq!(broadcast(&[4, 3], &[2, 3]), None);
        assert_eq!(broadcast(&[], &[2]), Some(vec![2]));
    }
}
