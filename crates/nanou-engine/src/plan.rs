//! Static memory planning: one byte arena, lifetime-based offsets, greedy best-fit.
//!
//! The planner only sees buffer sizes and which step reads and writes which buffer, so the
//! host runtime and the compile-time macro share it unchanged. A buffer lives from the step that
//! writes it to the last step that reads it; graph inputs live from before the first step and
//! graph outputs until after the last, so the caller can fill and read them around a run.

use crate::program::{BufferId, Program, Step};

/// Byte alignment of every offset in the arena. 16 keeps int32/f32 tensors aligned on any target
/// and lets SIMD loads start on a boundary.
pub const ARENA_ALIGN: usize = 16;

/// What the planner needs of one step.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct StepIo {
    /// Buffers the step reads.
    pub inputs: Vec<BufferId>,
    /// Buffers the step writes.
    pub outputs: Vec<BufferId>,
    /// Inputs whose storage the step may overwrite with its (single) output, because the
    /// kernel is elementwise and reads element `i` before it writes element `i`.
    pub in_place: Vec<BufferId>,
}

impl StepIo {
    /// The planner's view of a program step.
    pub fn of(step: &Step) -> Self {
        StepIo {
            inputs: step.inputs.clone(),
            outputs: vec![step.output],
            in_place: step.in_place_inputs(),
        }
    }
}

/// Live interval of a buffer, in step indexes: written at `start`, last read at `end`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Lifetime {
    /// First step that needs the buffer (-1 for graph inputs: filled before step 0).
    pub start: isize,
    /// Last step that needs the buffer (`steps.len()` for graph outputs: read after the run).
    pub end: isize,
}

impl Lifetime {
    /// Whether two buffers are needed at the same time.
    pub fn overlaps(self, other: Lifetime) -> bool {
        self.start <= other.end && other.start <= self.end
    }
}

/// The memory plan: one offset per buffer in a single arena of `peak_bytes`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ArenaPlan {
    /// Byte offset of each buffer (indexed by [`BufferId`]).
    pub offsets: Vec<usize>,
    /// Size in bytes of each buffer.
    pub sizes: Vec<usize>,
    /// Live interval of each buffer.
    pub lifetimes: Vec<Lifetime>,
    /// Arena size needed to run the program.
    pub peak_bytes: usize,
    /// Pairs `(output, input)` that the planner placed on the same bytes (in-place steps).
    pub shared: Vec<(BufferId, BufferId)>,
}

impl ArenaPlan {
    /// Byte range of a buffer in the arena.
    pub fn range(&self, b: BufferId) -> std::ops::Range<usize> {
        self.offsets[b]..self.offsets[b] + self.sizes[b]
    }
}

/// Plans the arena of a lowered program.
pub fn plan(program: &Program) -> ArenaPlan {
    let sizes: Vec<usize> = program.buffers.iter().map(|b| b.byte_len()).collect();
    let io: Vec<StepIo> = program.steps.iter().map(StepIo::of).collect();
    plan_io(&sizes, &io, &program.inputs, &program.outputs)
}

/// Plans an arena for `sizes.len()` buffers used by `steps` (in execution order).
/// Buffers no step touches and that are not graph inputs/outputs get size-0 slots at offset 0.
pub fn plan_io(
    sizes: &[usize],
    steps: &[StepIo],
    inputs: &[BufferId],
    outputs: &[BufferId],
) -> ArenaPlan {
    let lifetimes = lifetimes(sizes.len(), steps, inputs, outputs);
    let groups = in_place_groups(sizes, steps, &lifetimes, inputs, outputs);
    let mut offsets = vec![0usize; sizes.len()];
    let mut shared = Vec::new();
    let mut placed: Vec<(usize, usize, Lifetime)> = Vec::new(); // (offset, size, lifetime)
    let mut order: Vec<&Group> = groups.iter().filter(|g| g.size > 0).collect();
    // Largest first, then earliest: the classic greedy-by-size order (TFLite's
    // GreedyMemoryPlanner); big buffers placed early leave small gaps for small ones.
    order.sort_by_key(|g| (std::cmp::Reverse(g.size), g.life.start, g.members[0]));
    for g in order {
        let off = best_fit(&placed, g.size, g.life);
        placed.push((off, g.size, g.life));
        for &m in &g.members {
            offsets[m] = off;
        }
        for w in g.members.windows(2) {
            shared.push((w[1], w[0]));
        }
    }
    let peak_bytes = placed.iter().map(|&(o, s, _)| o + s).max().unwrap_or(0);
    ArenaPlan {
        offsets,
        sizes: sizes.to_vec(),
        lifetimes,
        peak_bytes,
        shared,
    }
}

/// Rounds `n` up to the arena alignment.
pub fn align_up(n: usize) -> usize {
    n.div_ceil(ARENA_ALIGN) * ARENA_ALIGN
}

fn lifetimes(
    n: usize,
    steps: &[StepIo],
    inputs: &[BufferId],
    outputs: &[BufferId],
) -> Vec<Lifetime> {
    let mut life = vec![
        Lifetime {
            start: isize::MAX,
            end: isize::MIN
        };
        n
    ];
    let mut touch = |b: BufferId, t: isize| {
        let l = &mut life[b];
        l.start = l.start.min(t);
        l.end = l.end.max(t);
    };
    for &b in inputs {
        touch(b, -1);
    }
    for (i, s) in steps.iter().enumerate() {
        for &b in s.inputs.iter().chain(&s.outputs) {
            touch(b, i as isize);
        }
    }
    for &b in outputs {
        touch(b, steps.len() as isize);
    }
    for l in &mut life {
        if l.start > l.end {
            *l = Lifetime { start: 0, end: -1 }; // unused: overlaps nothing
        }
    }
    life
}

/// Buffers that share storage (an in-place chain), with their merged lifetime and size.
struct Group {
    members: Vec<BufferId>,
    size: usize,
    life: Lifetime,
}

/// Merges an in-place step's output into its input when the input dies at that step, is not a
/// graph input or output (the caller fills/reads those around the run) and is at least as large.
fn in_place_groups(
    sizes: &[usize],
    steps: &[StepIo],
    life: &[Lifetime],
    inputs: &[BufferId],
    outputs: &[BufferId],
) -> Vec<Group> {
    let mut group_of: Vec<usize> = (0..sizes.len()).collect();
    let mut groups: Vec<Group> = (0..sizes.len())
        .map(|b| Group {
            members: vec![b],
            size: align_up(sizes[b]),
            life: life[b],
        })
        .collect();
    let pinned = |b: BufferId| inputs.contains(&b) || outputs.contains(&b);
    for (i, s) in steps.iter().enumerate() {
        let [out] = s.outputs[..] else { continue };
        if pinned(out) || group_of[out] != out || groups[out].members.len() != 1 {
            continue;
        }
        let candidate = s.in_place.iter().copied().find(|&inp| {
            let dies_here = groups[group_of[inp]].life.end == i as isize;
            // An input read twice (x + x) stays out of place: the in-place kernels alias one operand.
            let once = s.inputs.iter().filter(|&&b| b == inp).count() == 1;
            dies_here && once && !pinned(inp) && sizes[inp] >= sizes[out] && inp != out
        });
        if let Some(inp) = candidate {
            let gi = group_of[inp];
            let moved = std::mem::take(&mut groups[out].members);
            groups[out].size = 0;
            let g = &mut groups[gi];
            g.members.extend(moved);
            g.life.end = g.life.end.max(life[out].end);
            group_of[out] = gi;
        }
    }
    groups.retain(|g| !g.members.is_empty());
    groups
}

/// Lowest-waste offset for a block of `size` bytes among placed blocks alive at the same time.
fn best_fit(placed: &[(usize, usize, Lifetime)], size: usize, life: Lifetime) -> usize {
    let mut busy: Vec<(usize, usize)> = placed
        .iter()
        .filter(|p| p.2.overlaps(life))
        .map(|&(o, s, _)| (o, o + s))
        .collect();
    busy.sort_unstable();
    let mut best: Option<(usize, usize)> = None; // (gap size, offset)
    let mut cursor = 0;
    for (lo, hi) in busy {
        if lo >= cursor + size {
            let gap = lo - cursor;
            if best.is_none_or(|(g, _)| gap < g) {
                best = Some((gap, cursor));
            }
        }
        cursor = cursor.max(hi);
    }
    best.map_or(cursor, |(_, off)| off)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(inputs: &[usize], outputs: &[usize]) -> StepIo {
        StepIo {
            inputs: inputs.to_vec(),
            outputs: outputs.to_vec(),
            in_place: vec![],
        }
    }

    #[test]
    fn chain_reuses_memory_of_dead_tensors() {
        // 0 -> 1 -> 2 -> 3, all 64 bytes: at most two are live at once.
        let steps = [step(&[0], &[1]), step(&[1], &[2]), step(&[2], &[3])];
        let p = plan_io(&[64; 4], &steps, &[0], &[3]);
        assert_eq!(p.peak_bytes, 128);
    }

    #[test]
    fn skip_connection_keeps_tensor_alive_until_last_consumer() {
        // 0 -> 1 -> 2; add(0, 2) -> 3. Buffer 0 must survive steps 0..=2.
        let steps = [step(&[0], &[1]), step(&[1], &[2]), step(&[0, 2], &[3])];
        let p = plan_io(&[32; 4], &steps, &[0], &[3]);
        assert_eq!(p.lifetimes[0], Lifetime { start: -1, end: 2 });
        assert!(p.range(0).end <= p.range(1).start || p.range(1).end <= p.range(0).start);
        assert!(p.range(0).end <= p.range(2).start || p.range(2).end <= p.range(0).start);
        assert_eq!(p.peak_bytes, 96);
    }

    #[test]
    fn in_place_step_shares_its_dying_input() {
        let mut s1 = step(&[1], &[2]);
        s1.in_place = vec![1];
        let steps = [step(&[0], &[1]), s1, step(&[2], &[3])];
        let p = plan_io(&[48, 48, 48, 48], &steps, &[0], &[3]);
        assert_eq!(p.offsets[1], p.offsets[2]);
        assert_eq!(p.shared, vec![(2, 1)]);
    }

    #[test]
    fn offsets_are_aligned() {
        let steps = [step(&[0], &[1]), step(&[0, 1], &[2])];
        let p = plan_io(&[3, 5, 7], &steps, &[0], &[2]);
        assert!(p.offsets.iter().all(|o| o % ARENA_ALIGN == 0));
    }
}
