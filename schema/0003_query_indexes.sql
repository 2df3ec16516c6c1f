-- flarerig catalogue, version 3: indexes for the pair queries of `catalog pairs`, `export` and `eval`
-- on catalogues of a million captures (bench: flarerig_bench --only catalog).
CREATE INDEX pair_confidence ON pair(confidence);
CREATE INDEX capture_degradation ON capture(degradation_id);
CREATE INDEX capture_captured_at ON capture(captured_at);
CREATE INDEX degradation_kind ON degradation(kind);
