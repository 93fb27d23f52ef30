"""The closed-loop pHRC simulator: robot, operator, EEG, classifier and agent."""
