"""The tables as pandas DataFrames (imported only when pandas is installed).

A column of a :class:`Table` also takes a position, as a numpy array does:
``run.series["D"][-1]`` is the last row's D whether the tables are dicts of
arrays or DataFrames (a plain pandas Series reads ``-1`` as an index label).
"""

import numbers

import pandas


class Column(pandas.Series):
    """A column whose integers in ``[]`` are positions (``iloc``)."""

    @property
    def _constructor(self):
        return Column

    def __getitem__(self, key):
        if isinstance(key, numbers.Integral) and not isinstance(key, bool):
            return self.iloc[key]
        return super().__getitem__(key)


class Table(pandas.DataFrame):
    """A DataFrame whose columns are :class:`Column` objects."""

    @property
    def _constructor(self):
        return Table

    @property
    def _constructor_sliced(self):
        return Column


def read_csv(path):
    """A CSV file as a :class:`Table`."""
    return Table(pandas.read_csv(path))
