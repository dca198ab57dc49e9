#pragma once
// The base of the collision layer's own Bullet shapes (ConvexHullShape,
// SweptConvexShape): a convex body given by its support mapping alone
// (Eq. 14), for GJK/EPA queries. Internal to the collision layer.
//
// What the subclasses share: no mass properties (a collision-only shape),
// a margin fixed at construction that setMargin does not change (an exact
// hull keeps 0; a swept sphere keeps its base's radius), and Bullet's
// batched support query answered one direction at a time.

#include <BulletCollision/CollisionShapes/btConvexInternalShape.h>

namespace trajopt::collision {

class SupportShape : public btConvexInternalShape {
 public:
  BT_DECLARE_ALIGNED_ALLOCATOR();

  void batchedUnitVectorGetSupportingVertexWithoutMargin(const btVector3* vectors,
                                                         btVector3* supports,
                                                         int count) const final {
    for (int i = 0; i < count; ++i) supports[i] = localGetSupportingVertexWithoutMargin(vectors[i]);
  }
  void calculateLocalInertia(btScalar, btVector3& inertia) const final { inertia.setZero(); }
  void setMargin(btScalar) final {}

 protected:
  explicit SupportShape(btScalar margin) {
    m_shapeType = CUSTOM_CONVEX_SHAPE_TYPE;
    m_collisionMargin = margin;
  }
};

}  // namespace trajopt::collision
