//! Generate-and-rank pre-visualization, ranking half (thesis §4.4–4.5): plausibility measures
//! (deformation, residual, collision, diversity, preference), Müller relational features with
//! DTW for scene similarity (Eqs. 4.9–4.10), VisualRank and DivRank over the similarity graph, an
//! MDS view of the candidate set, and refinements such as action replacement by dynamic
//! programming (Eqs. 4.11–4.13) and partner changing. Tracked by issue 8.
