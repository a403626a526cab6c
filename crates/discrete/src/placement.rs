//! Helper threads start on another core than the thread that starts them (Linux; elsewhere this
//! does nothing).
//!
//! Linux wakes a new thread on its parent's core when the other cores are idle, and a virtual
//! machine's idle core can take milliseconds to pick up work. On the 2-core machine class cpnav
//! is tested on, the obstacles-CSV helper shared the busy caller's core for about 5 ms (a perf
//! timeline showed the two threads taking turns, tick by tick) before the scheduler moved it,
//! which made a parallel read no faster than a serial one. So a helper asks, once at its start, to
//! move to a core other than the caller's: an affinity of that one core (the kernel moves the
//! thread before the call returns), then the whole inherited mask back, so the scheduler stays
//! free to move it later. It is a hint: a failing call changes nothing and is not an error.

/// The caller's core, taken where the helpers are started.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Spread {
    #[cfg_attr(not(target_os = "linux"), allow(dead_code))]
    caller: Option<usize>,
}

impl Spread {
    /// Notes the calling thread's core.
    pub(crate) fn here() -> Self {
        #[cfg(target_os = "linux")]
        let caller = nix::sched::sched_getcpu().ok();
        #[cfg(not(target_os = "linux"))]
        let caller = None;
        Spread { caller }
    }

    /// Called first thing in helper number `helper` (0, 1, ...): moves it to the `helper`-th
    /// allowed core other than the caller's (cycling if there are more helpers than cores).
    pub(crate) fn enter(&self, helper: usize) {
        #[cfg(target_os = "linux")]
        {
            use nix::sched::{CpuSet, sched_getaffinity, sched_setaffinity};
            use nix::unistd::Pid;
            let Some(caller) = self.caller else {
                return;
            };
            let me = Pid::from_raw(0);
            let Ok(allowed) = sched_getaffinity(me) else {
                return;
            };
            let others: Vec<usize> = (0..CpuSet::count())
                .filter(|&c| c != caller && allowed.is_set(c).unwrap_or(false))
                .collect();
            let Some(&target) = others.get(helper % others.len().max(1)) else {
                return;
            };
            let mut one = CpuSet::new();
            if one.set(target).is_ok() && sched_setaffinity(me, &one).is_ok() {
                let _ = sched_setaffinity(me, &allowed);
            }
        }
        #[cfg(not(target_os = "linux"))]
        let _ = helper;
    }
}

#[cfg(test)]
mod tests {
    use super::Spread;

    #[test]
    fn a_helper_keeps_its_whole_mask_after_the_move() {
        let spread = Spread::here();
        #[cfg(target_os = "linux")]
        let before = nix::sched::sched_getaffinity(nix::unistd::Pid::from_raw(0)).ok();
        let after = std::thread::spawn(move || {
            spread.enter(0);
            #[cfg(target_os = "linux")]
            {
                nix::sched::sched_getaffinity(nix::unistd::Pid::from_raw(0)).ok()
            }
        })
        .join()
        .expect("the helper runs");
        #[cfg(target_os = "linux")]
        assert_eq!(before, after, "the inherited mask is restored");
        #[cfg(not(target_os = "linux"))]
        let _ = after;
    }
}
