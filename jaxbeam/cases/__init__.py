"""Reference problems, not the chain: the thesis's two beams, the piezo-laminated Timoshenko beam of
sec. 4.4.1 and the published-table comparisons (``data/``)."""
