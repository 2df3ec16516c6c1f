-- flarerig catalogue: this dataset root's rig identity, a random UUID (v4) made once, when the catalogue is
-- created or upgraded. A shared (lab) catalogue keys every synced row by it, so ids from different rigs
-- never collide (docs/lab.md). It never changes; a copied dataset root carries the same identity.

CREATE TABLE rig_identity (
  id          INTEGER PRIMARY KEY CHECK (id = 1),
  uid         TEXT NOT NULL CHECK (length(uid) = 36),
  created_at  TEXT NOT NULL
);

INSERT INTO rig_identity(id, uid, created_at)
SELECT 1, lower(hex(randomblob(4)) || '-' || hex(randomblob(2)) || '-4' || substr(hex(randomblob(2)), 2) || '-' ||
                substr('89ab', 1 + (abs(random()) % 4), 1) || substr(hex(randomblob(2)), 2) || '-' || hex(randomblob(6))),
       strftime('%Y-%m-%dT%H:%M:%SZ', 'now');

CREATE TRIGGER rig_identity_no_update BEFORE UPDATE ON rig_identity BEGIN
  SELECT RAISE(ABORT, 'the rig identity never changes');
END;
CREATE TRIGGER rig_identity_no_delete BEFORE DELETE ON rig_identity BEGIN
  SELECT RAISE(ABORT, 'the rig identity never changes');
END;
