"""Small builders shared by the tests, one module a job, each named in its docstring: e.g. `tiny` (a tiny
text model and config), `demo_files` (fake demo files and the store built from them), `cli` (fast
`clsdp train` options, one-line refusals), `fit` (a model fitted to one batch), `policies` (a policy that
records its observations), `end_to_end` (a two-step training and a short rollout)."""
