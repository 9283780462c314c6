"""Issue 17, class 3: a bag's summary cannot make a reader see messages twice or miss them.
bag.reader.Bag finds messages through the summary's chunk index, which must index exactly
the chunks the verified pass read; a bag without an index (or without chunks) is read
through that pass."""
import pytest
from cli_child import assert_refused, rpr_flex
from mcap.writer import IndexType, Writer

import hostile_bags
from rpr_flex_ros import topics
from rpr_flex_ros.bag.reader import Bag

POSE, REF = topics.PLATFORM_POSE, topics.REFERENCE_POSE
CHANNELS = [(POSE.name, POSE.type, None), (REF.name, REF.type, None)]
RECORDS = [(i, k * 10 ** 7, hostile_bags.pose(k * 10 ** 7, 0.001 * k))
           for k in range(101) for i in (0, 1)]


def test_a_chunk_indexed_twice_is_refused(tmp_path, monkeypatch):
    # a summary that lists the first chunk twice made mcap's reader yield its messages
    # twice: 2 copies of each pose, analysed as if recorded
    real = Writer.finish

    def finish(self):
        self._Writer__finalize_chunk()
        indexes = self._Writer__chunk_indices
        indexes.append(indexes[0])
        real(self)

    monkeypatch.setattr(Writer, "finish", finish)
    path = tmp_path / "twice.mcap"
    hostile_bags.write(path, CHANNELS, RECORDS, chunk_size=2048)
    monkeypatch.undo()
    assert_refused(rpr_flex("analyze", path), str(path), "indexes", "chunks")


@pytest.mark.parametrize("options", [{"index_types": IndexType.NONE},
                                     {"use_chunking": False}])
def test_a_bag_without_a_chunk_index_reads_the_same_messages(tmp_path, options):
    indexed, other = tmp_path / "indexed.mcap", tmp_path / "other.mcap"
    hostile_bags.write(indexed, CHANNELS, RECORDS, chunk_size=2048)
    hostile_bags.write(other, CHANNELS, RECORDS, chunk_size=2048, **options)
    with Bag(indexed) as a, Bag(other) as b:
        assert not b.summary.chunk_indexes
        assert list(a.raw()) == list(b.raw()) and len(list(a.raw())) == 202
