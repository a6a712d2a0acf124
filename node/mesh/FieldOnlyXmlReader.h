// A .vtu reader that reads a piece's point and cell data arrays but not its points and cells
// (internal to node/mesh): the field of a time step whose geometry is already held. The output's
// points are left unset and its cells empty; only its point and cell data are meant to be used.
#pragma once
#include <vtkXMLUnstructuredGridReader.h>

namespace pbvr::mesh_detail {

class FieldOnlyXmlReader : public vtkXMLUnstructuredGridReader {
 public:
  static FieldOnlyXmlReader* New();
  vtkTypeMacro(FieldOnlyXmlReader, vtkXMLUnstructuredGridReader);

 protected:
  FieldOnlyXmlReader() = default;
  // vtkXMLUnstructuredGridReader reads the cells, vtkXMLUnstructuredDataReader the points, then
  // vtkXMLDataReader the arrays: only the last is done.
  int ReadPieceData() override { return vtkXMLDataReader::ReadPieceData(); }
};

}  // namespace pbvr::mesh_detail
