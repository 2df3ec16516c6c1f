-- flarerig catalogue, version 4: |shift| as an indexed (virtual, generated) column, so "sort by shift"
-- and "max shift" queries do not compute it for a million rows.
ALTER TABLE pair ADD COLUMN shift_px REAL GENERATED ALWAYS AS (sqrt(dx_px * dx_px + dy_px * dy_px)) VIRTUAL;
CREATE INDEX pair_shift ON pair(shift_px);
