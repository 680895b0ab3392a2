"""Reports built on the model and the controller: accuracy against time
(``bench accuracy``), the paper's figures and docs/validation.md
(``figures``), the validity map, and the figures of the commands that draw."""
