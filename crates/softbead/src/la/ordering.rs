//! Fill-reducing orderings for sparse factorisations: METIS nested dissection on a
//! compressed graph.
//!
//! Unknowns that share their sparsity (the three velocity components of one node)
//! are grouped first; METIS orders the graph of groups (nine times fewer edges
//! than the dof graph for P2 velocities), and each group's unknowns are then
//! numbered consecutively, which also gives the supernodal factorisation
//! contiguous blocks.

use super::SparsityPattern;

/// A permutation `perm[new] = old` of the unknowns of `pattern` from METIS's
/// nested dissection of the graph whose vertices are the groups `group[i]`
/// (`0..num_groups`) of the unknowns. Returns `None` if METIS fails.
pub fn nested_dissection(
    pattern: &SparsityPattern,
    group: &[u32],
    num_groups: usize,
) -> Option<Vec<u32>> {
    assert_eq!(group.len(), pattern.nrows());
    // Adjacency of groups, without self loops.
    let mut rows: Vec<Vec<u32>> = vec![Vec::new(); num_groups];
    for i in 0..pattern.nrows() {
        let gi = group[i];
        let r = &mut rows[gi as usize];
        for &j in pattern.row(i) {
            let gj = group[j as usize];
            if gj != gi {
                r.push(gj);
            }
        }
    }
    let mut xadj: Vec<i32> = Vec::with_capacity(num_groups + 1);
    let mut adjncy: Vec<i32> = Vec::new();
    xadj.push(0);
    for r in rows.iter_mut() {
        r.sort_unstable();
        r.dedup();
        adjncy.extend(r.iter().map(|&g| g as i32));
        xadj.push(i32::try_from(adjncy.len()).ok()?);
    }
    let mut n = num_groups as i32;
    let mut perm = vec![0i32; num_groups];
    let mut iperm = vec![0i32; num_groups];
    if num_groups == 0 {
        return Some(Vec::new());
    }
    // METIS draws from a random number generator that is process-global state
    // (GKlib's), seeded at each call: two calls at once (simulations run on
    // threads of one process) would interleave their draws, and the ordering,
    // so the factorisation's last bits, would depend on scheduling. One call
    // at a time keeps every ordering that of a call alone.
    static METIS: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one_at_a_time = METIS
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    // SAFETY: the arrays have the sizes METIS_NodeND requires (xadj: n+1,
    // adjncy: xadj[n], perm/iperm: n); null weights and options mean defaults.
    let status = unsafe {
        metis_sys::METIS_NodeND(
            &mut n,
            xadj.as_mut_ptr(),
            adjncy.as_mut_ptr(),
            std::ptr::null_mut(),
            std::ptr::null_mut(),
            perm.as_mut_ptr(),
            iperm.as_mut_ptr(),
        )
    };
    if status != metis_sys::rstatus_et_METIS_OK {
        return None;
    }
    // Members of each group, in index order.
    let mut start = vec![0usize; num_groups + 1];
    for &g in group {
        start[g as usize + 1] += 1;
    }
    for k in 0..num_groups {
        start[k + 1] += start[k];
    }
    let mut members = vec![0u32; group.len()];
    let mut next = start.clone();
    for (i, &g) in group.iter().enumerate() {
        members[next[g as usize]] = i as u32;
        next[g as usize] += 1;
    }
    let mut out = Vec::with_capacity(group.len());
    for &g in &perm {
        let g = g as usize;
        out.extend_from_slice(&members[start[g]..start[g + 1]]);
    }
    Some(out)
}
