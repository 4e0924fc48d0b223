//! The undirected edge graph of a GWR network, with edge ages.
//!
//! Edges are pair data, so they live in one graph (as contacts do in a
//! physics engine), not as one entity per pair. Each edge is stored once, in a
//! slot; each neuron keeps a short list of (neighbour, slot) links. An edge's
//! age is `clock - stamp`: aging every edge (the reference rule) is one
//! increment of the clock, aging one neuron's edges (Marsland's rule) lowers
//! their stamps, and creating or refreshing an edge sets its stamp to the
//! clock. So neither rule walks all edges on every sample.

/// One live edge, as the file format and tests see it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Edge {
    /// The lower neuron index.
    pub a: u32,
    /// The higher neuron index.
    pub b: u32,
    /// The edge's age.
    pub age: u64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Slot {
    a: u32,
    b: u32,
    stamp: i64,
    live: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Link {
    neighbour: u32,
    slot: u32,
}

/// The edges of one network. Two graphs are equal when they span the same
/// neurons and hold the same edges with the same ages, however their slots
/// are laid out.
#[derive(Clone, Debug, Default)]
pub struct EdgeGraph {
    links: Vec<Vec<Link>>,
    slots: Vec<Slot>,
    free: Vec<u32>,
    clock: i64,
    live: usize,
}

impl EdgeGraph {
    /// Bytes of heap the graph holds (its buffers' capacities).
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        self.links.capacity() * size_of::<Vec<Link>>()
            + self
                .links
                .iter()
                .map(|l| l.capacity() * size_of::<Link>())
                .sum::<usize>()
            + self.slots.capacity() * size_of::<Slot>()
            + self.free.capacity() * size_of::<u32>()
    }

    /// A graph over `neurons` neurons without edges.
    pub fn new(neurons: usize) -> EdgeGraph {
        EdgeGraph {
            links: vec![Vec::new(); neurons],
            ..EdgeGraph::default()
        }
    }

    /// Number of neurons the graph spans.
    pub fn neurons(&self) -> usize {
        self.links.len()
    }

    /// Number of live edges.
    pub fn len(&self) -> usize {
        self.live
    }

    /// No edges at all.
    pub fn is_empty(&self) -> bool {
        self.live == 0
    }

    /// Adds a neuron without edges; returns its index.
    pub fn push_neuron(&mut self) -> u32 {
        self.links.push(Vec::new());
        (self.links.len() - 1) as u32
    }

    /// Number of edges of neuron `i`.
    pub fn degree(&self, i: u32) -> usize {
        self.links[i as usize].len()
    }

    /// The neighbours of neuron `i`, in link order.
    pub fn neighbours(&self, i: u32) -> impl Iterator<Item = u32> + '_ {
        self.links[i as usize].iter().map(|l| l.neighbour)
    }

    fn find(&self, i: u32, j: u32) -> Option<u32> {
        self.links[i as usize]
            .iter()
            .find(|l| l.neighbour == j)
            .map(|l| l.slot)
    }

    /// The `slot`-th neighbour of neuron `i` (`slot < degree(i)`).
    pub fn neighbour_at(&self, i: u32, slot: usize) -> u32 {
        self.links[i as usize][slot].neighbour
    }

    /// Whether the edge i-j exists.
    pub fn contains(&self, i: u32, j: u32) -> bool {
        self.find(i, j).is_some()
    }

    /// The age of edge i-j, if it exists.
    pub fn age(&self, i: u32, j: u32) -> Option<u64> {
        self.find(i, j).map(|s| self.age_of(s))
    }

    fn age_of(&self, slot: u32) -> u64 {
        (self.clock - self.slots[slot as usize].stamp) as u64
    }

    /// Creates edge i-j with age 0, or resets an existing one to age 0.
    pub fn connect(&mut self, i: u32, j: u32) {
        debug_assert_ne!(i, j, "a GWR edge joins two different neurons");
        if let Some(slot) = self.find(i, j) {
            self.slots[slot as usize].stamp = self.clock;
            return;
        }
        let record = Slot {
            a: i.min(j),
            b: i.max(j),
            stamp: self.clock,
            live: true,
        };
        let slot = match self.free.pop() {
            Some(slot) => {
                self.slots[slot as usize] = record;
                slot
            }
            None => {
                self.slots.push(record);
                (self.slots.len() - 1) as u32
            }
        };
        self.links[i as usize].push(Link { neighbour: j, slot });
        self.links[j as usize].push(Link { neighbour: i, slot });
        self.live += 1;
    }

    /// Creates edge i-j with the given age (used when loading a file).
    pub fn connect_aged(&mut self, i: u32, j: u32, age: u64) {
        self.connect(i, j);
        if let Some(slot) = self.find(i, j) {
            self.slots[slot as usize].stamp = self.clock - age as i64;
        }
    }

    fn remove_slot(&mut self, slot: u32) {
        let Slot { a, b, .. } = self.slots[slot as usize];
        for (from, to) in [(a, b), (b, a)] {
            let links = &mut self.links[from as usize];
            if let Some(pos) = links.iter().position(|l| l.neighbour == to) {
                // Neighbour updates are independent of each other, so their
                // order carries no meaning and swap_remove is safe.
                links.swap_remove(pos);
            }
        }
        self.slots[slot as usize].live = false;
        self.free.push(slot);
        self.live -= 1;
    }

    /// Removes edge i-j if it exists.
    pub fn disconnect(&mut self, i: u32, j: u32) {
        if let Some(slot) = self.find(i, j) {
            self.remove_slot(slot);
        }
    }

    /// Ages every edge by one.
    pub fn age_all(&mut self) {
        self.clock += 1;
    }

    /// Ages the edges of neuron `i` by one.
    pub fn age_edges_of(&mut self, i: u32) {
        for link in &self.links[i as usize] {
            self.slots[link.slot as usize].stamp -= 1;
        }
    }

    /// Removes the edges of neuron `i` older than `max_age`; returns how many.
    pub fn prune_edges_of(&mut self, i: u32, max_age: u32) -> usize {
        let old: Vec<u32> = self.links[i as usize]
            .iter()
            .map(|l| l.slot)
            .filter(|&s| self.age_of(s) > u64::from(max_age))
            .collect();
        for &slot in &old {
            self.remove_slot(slot);
        }
        old.len()
    }

    /// Removes every edge older than `max_age`; returns how many.
    pub fn prune_all(&mut self, max_age: u32) -> usize {
        let old: Vec<u32> = (0..self.slots.len() as u32)
            .filter(|&s| self.slots[s as usize].live && self.age_of(s) > u64::from(max_age))
            .collect();
        for &slot in &old {
            self.remove_slot(slot);
        }
        old.len()
    }

    /// Indices of the neurons without an edge, ascending.
    pub fn isolated(&self) -> Vec<u32> {
        (0..self.links.len() as u32)
            .filter(|&i| self.links[i as usize].is_empty())
            .collect()
    }

    /// Drops the neurons in `removed` (ascending, all without edges) and
    /// renumbers the survivors, keeping their relative order.
    pub fn remove_isolated_neurons(&mut self, removed: &[u32]) {
        debug_assert!(removed.iter().all(|&i| self.links[i as usize].is_empty()));
        let remap = renumbering(self.links.len(), removed);
        let mut keep = remap.iter();
        self.links
            .retain(|_| keep.next().is_some_and(Option::is_some));
        let new_index = |i: u32| remap[i as usize].unwrap_or(u32::MAX);
        for links in &mut self.links {
            for link in links.iter_mut() {
                link.neighbour = new_index(link.neighbour);
            }
        }
        for slot in self.slots.iter_mut().filter(|s| s.live) {
            let (a, b) = (new_index(slot.a), new_index(slot.b));
            slot.a = a.min(b);
            slot.b = a.max(b);
        }
    }

    /// Every live edge as (lower, higher, age), sorted: the canonical form
    /// that files store and tests compare.
    pub fn edges(&self) -> Vec<Edge> {
        let mut edges: Vec<Edge> = (0..self.slots.len() as u32)
            .filter(|&s| self.slots[s as usize].live)
            .map(|s| {
                let slot = self.slots[s as usize];
                Edge {
                    a: slot.a,
                    b: slot.b,
                    age: self.age_of(s),
                }
            })
            .collect();
        edges.sort_unstable();
        edges
    }
}

impl PartialEq for EdgeGraph {
    fn eq(&self, other: &Self) -> bool {
        self.neurons() == other.neurons() && self.edges() == other.edges()
    }
}

/// For `len` items of which `removed` (ascending) go, each item's new index.
pub fn renumbering(len: usize, removed: &[u32]) -> Vec<Option<u32>> {
    let mut out = Vec::with_capacity(len);
    let mut gone = removed.iter().peekable();
    let mut next = 0u32;
    for i in 0..len as u32 {
        if gone.peek() == Some(&&i) {
            gone.next();
            out.push(None);
        } else {
            out.push(Some(next));
            next += 1;
        }
    }
    out
}

/// Removes the rows of `removed` (ascending indices) from a flat row-major
/// buffer with rows of `width` values, keeping the survivors' order.
pub fn remove_rows<T: Copy>(data: &mut Vec<T>, width: usize, removed: &[u32]) {
    if removed.is_empty() || width == 0 {
        return;
    }
    let rows = data.len() / width;
    let mut write = 0;
    let mut gone = removed.iter().peekable();
    for row in 0..rows {
        if gone.peek() == Some(&&(row as u32)) {
            gone.next();
            continue;
        }
        if write != row {
            data.copy_within(row * width..(row + 1) * width, write * width);
        }
        write += 1;
    }
    data.truncate(write * width);
}
