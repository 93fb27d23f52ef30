"""The study's figures and the HTML report, drawn from neuroadapt's tidy tables."""
