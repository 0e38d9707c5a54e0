//! Generate-and-rank pre-visualization, generation half (thesis §4.2–4.3): a labelled motion
//! database (verbs, adverbs, phrases, active/responsive roles, contacts), the motion graph with
//! pose-and-velocity transition distances and strongly connected pruning, the connecting-path
//! table, the event graph that describes who does what to whom, the motion cascade, cycle
//! analysis and ordering, cycle sampling (Eqs. 4.1–4.5) and Laplacian motion editing with time
//! warping, producing synchronized multi-character candidate scenes. Tracked by issues 6 and 7.
