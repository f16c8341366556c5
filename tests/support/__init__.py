"""What the tests share besides fixtures: worlds built by hand (``worlds``), an independent
reference for search coverage (``coverage``), replay pages driven in headless Chromium
(``replay``), and two algorithms whose records look alike (``twins``)."""
