// DBSPlan — BSD 3-Clause licence, see LICENSE.
#ifndef dbsCheckedSetter_h
#define dbsCheckedSetter_h

/// Defines `void CLASS::Set##NAME(TYPE value)`: a value outside [LO, HI] is an
/// error naming the property and the range, and the old value is kept (the
/// project's rule: out of range is refused, not clamped); else set + Modified.
#define DBS_CHECKED_SETTER(CLASS, NAME, TYPE, LO, HI)                                       \
  void CLASS::Set##NAME(TYPE value)                                                         \
  {                                                                                         \
    if (!(value >= (LO) && value <= (HI)))                                                  \
    {                                                                                       \
      vtkErrorMacro(#NAME " " << value << " is outside [" << (LO) << ", " << (HI) << "]."); \
      return;                                                                               \
    }                                                                                       \
    if (this->NAME != value)                                                                \
    {                                                                                       \
      this->NAME = value;                                                                   \
      this->Modified();                                                                     \
    }                                                                                       \
  }

#endif
