    <root BTCPP_format="4">
       <BehaviorTree>
          <TryCatch>
            <TestA/>
            <AlwaysFailure/>
            <TestB/>  <!-- catch -->
          </TryCatch>
       </BehaviorTree>
    </root>
