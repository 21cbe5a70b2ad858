"""One closed-loop procedure in the twin: set-up, imaging, guidance, the surgeon, scoring."""
