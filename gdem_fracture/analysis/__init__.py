"""Analysis tools: dispersion relations, f-k processing, effective modulus (the thesis-reproduction study);
crack analytics of a run's failure log (:mod:`.cracks`)."""
