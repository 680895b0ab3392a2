"""Reports built on the model and the controller: accuracy against time
(``cli.py bench accuracy``), the paper's figures and docs/validation.md
(``cli.py figures``), and the independent energy oracle they check against."""
